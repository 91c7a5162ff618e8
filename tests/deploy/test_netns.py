"""Multi-host deployment through network namespaces: topology, hosts runner, real probes.

A Zenoh router runs in ``wfd-router``; an echo client in ``wfd-agg`` and a pinger client in
``wfd-agents`` talk only through it (pub/sub round trips + liveliness PUT/DELETE). Skipped
where ``ip netns add`` is not permitted; the impaired run is skipped where the kernel has no
netem. Every test tears the topology down, also on failure.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from deploy.netns import __main__ as cli
from deploy.netns import hosts, topology

PERMITTED, WHY = topology.netns_permitted()
needs_netns = pytest.mark.skipif(not PERMITTED, reason=WHY)
NETEM = "delay 20ms loss 5%"
NETEM_DELAY_MS = 20.0


@pytest.fixture
def clean() -> Iterator[None]:
    topology.down()
    try:
        yield
    finally:
        topology.down()
    assert topology.existing_namespaces() == set()


def _ip(netns: str, *args: str) -> str:
    return subprocess.run(topology.netns_command(netns, ["ip", *args]), capture_output=True,
                          text=True, check=True).stdout


@needs_netns
def test_topology_up_is_idempotent_and_down_removes_everything(clean: None) -> None:
    topology.up()
    topology.up()  # again: rebuilt from scratch, not an error
    assert topology.existing_namespaces() == set(topology.NAMESPACES)
    assert f"{topology.ROUTER_IP}/24" in _ip(topology.ROUTER_NS, "addr", "show", "br0")
    for h in topology.HOSTS:
        assert f"{h.ip}/24" in _ip(h.netns, "addr", "show", topology.HOST_IF)
        assert "UP" in _ip(h.netns, "link", "show", "lo")
        assert f"master {topology.BRIDGE}" in _ip(topology.ROUTER_NS, "link", "show",
                                                  h.router_side_if)
    topology.down()
    topology.down()
    assert topology.existing_namespaces() == set()


@needs_netns
def test_a_failed_up_leaves_nothing_behind(clean: None) -> None:
    with pytest.raises(topology.NetnsError):
        topology.up(netem="no-such-netem-option 1")
    assert topology.existing_namespaces() == set()


def _check_probe(report: dict) -> None:
    assert report["exit_codes"] == {"wfd-router.router": 0, "wfd-agg.echo": 0,
                                    "wfd-agents.ping": 0}, report
    assert report["ok"] and report["n"] == 50
    assert report["alive_after_s"] is not None  # the echo's token reached the pinger
    assert report["delete_after_s"] is not None  # and so did its DELETE when it left
    assert 0 < report["min_ms"] <= report["median_ms"] <= report["max_ms"]


@needs_netns
def test_pub_sub_and_liveliness_through_the_router_clean(clean: None, tmp_path: Path) -> None:
    report = cli.probe(tmp_path, netem=None)
    print("netns round trip, clean:", json.dumps(report))
    _check_probe(report)


@needs_netns
def test_pub_sub_and_liveliness_through_the_router_with_netem(clean: None,
                                                              tmp_path: Path) -> None:
    ok, why = topology.netem_supported()
    if not ok:
        pytest.skip(f"netem impairment unavailable: {why}")
    report = cli.probe(tmp_path, netem=NETEM)
    print(f"netns round trip, netem {NETEM!r}:", json.dumps(report))
    _check_probe(report)
    # netem delays every packet leaving a host: a round trip leaves two hosts once each.
    assert report["min_ms"] >= 2 * NETEM_DELAY_MS


def test_hosts_files_are_validated() -> None:
    good = hosts.parse_hosts({"wfd-router": [{"cmd": "{python} -V", "service": True,
                                              "ready": "x", "name": "r"}],
                              "wfd-agg": ["echo {router_ip}:{port}", ["true"]]})
    assert [c.name for c in good] == ["r", "0-echo", "1-true"]
    assert good[1].argv == ("echo", f"{topology.ROUTER_IP}:{topology.ZENOH_PORT}")
    assert good[0].service and good[0].ready == "x"
    for bad, match in [({}, "non-empty"), ({"wfd-nowhere": []}, "unknown namespace"),
                       ({"wfd-agg": "true"}, "list"), ({"wfd-agg": [{"cmd": 3}]}, "cmd"),
                       ({"wfd-agg": [""]}, "empty"),
                       ({"wfd-agg": [{"cmd": "x", "sevrice": True}]}, "unknown keys"),
                       ({"wfd-agg": [{"cmd": "a", "name": "n"}, {"cmd": "b", "name": "n"}]},
                        "twice")]:
        with pytest.raises(ValueError, match=match):
            hosts.parse_hosts(bad)


def test_shipped_hosts_files_parse() -> None:
    for path in Path(cli.__file__).parent.glob("hosts.*.json"):
        assert hosts.load_hosts(path), path


def test_tc_is_found_off_path_in_the_sbin_directories(monkeypatch: pytest.MonkeyPatch) -> None:
    # under env -i the PATH has no sbin: a missing tc must not pass for a kernel without netem
    in_sbin = [f"{d}/tc" for d in topology.SBIN_DIRS if Path(d, "tc").is_file()]
    if not in_sbin:
        pytest.skip("no tc in /usr/sbin or /sbin (Debian package iproute2)")
    monkeypatch.setenv("PATH", "/nonexistent")
    assert topology.tc_path() == in_sbin[0]
    monkeypatch.setenv("PATH", "/nonexistent:/nothing-here")
    monkeypatch.setattr(topology, "SBIN_DIRS", ("/nonexistent-sbin",))
    assert topology.tc_path() == "tc"
