"""A private multi-host network from network namespaces: one router namespace, six hosts.

::

    wfd-plant   (10.77.0.2) ──┐
    wfd-agg     (10.77.0.3) ──┤
    wfd-agents  (10.77.0.4) ──┼── br0 in wfd-router (10.77.0.1)
    wfd-agents1 (10.77.0.5) ──┤   (wfd-agents1..3: more agent machines, for agent hosts)
    wfd-agents2 (10.77.0.6) ──┤
    wfd-agents3 (10.77.0.7) ──┘

Each host namespace gets one veth pair: ``wfd0`` inside the host, its peer ``v-<host>`` in
``wfd-router`` enslaved to the bridge ``br0``, which carries the router's address. Everything
(bridge, links, addresses) lives inside namespaces this module creates, so the machine's own
network is never touched, and deleting the namespaces removes all of it. Loopback is up in
each namespace. Optional impairment: ``tc qdisc add dev wfd0 root netem <spec>`` on every
host's link (egress of the host), so a host→host round trip through the router crosses the
impaired egress of both hosts once each.

Needs root (or CAP_NET_ADMIN+CAP_SYS_ADMIN), ``ip`` and ``tc``; netem also needs a kernel
with ``sch_netem`` (:func:`netem_supported`).
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
from dataclasses import dataclass

ROUTER_NS = "wfd-router"
SUBNET_PREFIX = "10.77.0"
PREFIX_LEN = 24
ROUTER_IP = f"{SUBNET_PREFIX}.1"
BRIDGE = "br0"
HOST_IF = "wfd0"
SBIN_DIRS = ("/usr/sbin", "/sbin")  # where Debian keeps tc, often off a non-login PATH
ZENOH_PORT = 7447  # the router's listening port in deployments and probes


@dataclass(frozen=True)
class Host:
    """A host namespace and its address on the private /24."""

    netns: str
    ip: str

    @property
    def router_side_if(self) -> str:
        return f"v-{self.netns.removeprefix('wfd-')}"[:15]  # Linux caps names at 15 bytes


# Agent processes (lone agents or agent hosts) go to these, in turn (deploy/netns/deployment.py)
AGENT_NAMESPACES: tuple[str, ...] = ("wfd-agents", "wfd-agents1", "wfd-agents2", "wfd-agents3")
HOSTS: tuple[Host, ...] = (Host("wfd-plant", f"{SUBNET_PREFIX}.2"),
                           Host("wfd-agg", f"{SUBNET_PREFIX}.3"),
                           *(Host(ns, f"{SUBNET_PREFIX}.{4 + k}")
                             for k, ns in enumerate(AGENT_NAMESPACES)))
NAMESPACES: tuple[str, ...] = (ROUTER_NS, *(h.netns for h in HOSTS))


class NetnsError(RuntimeError):
    """A namespace command failed; the message names the command and its stderr."""


class NetemUnsupported(NetnsError):
    """The kernel has no netem qdisc (CONFIG_NET_SCH_NETEM): impairment is impossible here."""


def tc_path() -> str:
    """The tc binary: from PATH, else from the sbin directories (a PATH without them, e.g.
    under ``env -i``, must not pass for a kernel without netem); plain "tc" if neither."""
    return shutil.which("tc") or shutil.which("tc", path=":".join(SBIN_DIRS)) or "tc"


def _run(argv: list[str], check: bool = True) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    if check and proc.returncode != 0:
        msg = f"{shlex.join(argv)} failed ({proc.returncode}): {proc.stderr.strip()}"
        if "qdisc kind is unknown" in proc.stderr and "netem" in argv:
            raise NetemUnsupported(msg + " — this kernel lacks sch_netem")
        raise NetnsError(msg)
    return proc


def existing_namespaces() -> set[str]:
    """Names of this topology's namespaces that exist now."""
    out = _run(["ip", "netns", "list"]).stdout
    names = {line.split()[0] for line in out.splitlines() if line.strip()}
    return names & set(NAMESPACES)


def down() -> None:
    """Delete every namespace of the topology (and so its links). Idempotent."""
    for ns in existing_namespaces():
        _run(["ip", "netns", "del", ns])


def up(netem: str | None = None) -> None:
    """Create the topology from scratch (an old one is removed first).

    ``netem``: e.g. ``"delay 20ms loss 5%"`` — applied on every host's ``wfd0``. On any
    failure the half-built topology is torn down before the error propagates.
    """
    down()
    try:
        for ns in NAMESPACES:
            _run(["ip", "netns", "add", ns])
            _run(["ip", "-n", ns, "link", "set", "lo", "up"])
        _run(["ip", "-n", ROUTER_NS, "link", "add", BRIDGE, "type", "bridge"])
        _run(["ip", "-n", ROUTER_NS, "addr", "add", f"{ROUTER_IP}/{PREFIX_LEN}", "dev", BRIDGE])
        _run(["ip", "-n", ROUTER_NS, "link", "set", BRIDGE, "up"])
        for h in HOSTS:
            # Both ends are created directly inside their namespaces: nothing in the root one.
            _run(["ip", "link", "add", HOST_IF, "netns", h.netns, "type", "veth", "peer",
                  "name", h.router_side_if, "netns", ROUTER_NS])
            _run(["ip", "-n", ROUTER_NS, "link", "set", h.router_side_if, "master", BRIDGE])
            _run(["ip", "-n", ROUTER_NS, "link", "set", h.router_side_if, "up"])
            _run(["ip", "-n", h.netns, "addr", "add", f"{h.ip}/{PREFIX_LEN}", "dev", HOST_IF])
            _run(["ip", "-n", h.netns, "link", "set", HOST_IF, "up"])
            if netem:
                _run(["ip", "netns", "exec", h.netns, tc_path(), "qdisc", "add", "dev", HOST_IF,
                      "root", "netem", *shlex.split(netem)])
    except BaseException:
        down()
        raise


def netns_permitted() -> tuple[bool, str]:
    """(True, "") if namespaces can be made here, else (False, why) — for test skips."""
    probe = "wfd-probe-permission"
    try:
        proc = _run(["ip", "netns", "add", probe], check=False)
    except (OSError, subprocess.SubprocessError) as err:
        return False, f"cannot run ip: {err}"
    if proc.returncode != 0:
        return False, f"'ip netns add' is not permitted: {proc.stderr.strip()}"
    _run(["ip", "netns", "del", probe], check=False)
    return True, ""


def netem_supported() -> tuple[bool, str]:
    """(True, "") if a netem qdisc can be attached (tried on a dummy link in a scratch
    namespace), else (False, why)."""
    probe = "wfd-probe-netem"
    _run(["ip", "netns", "add", probe])
    try:
        _run(["ip", "-n", probe, "link", "add", "d0", "type", "veth", "peer", "name", "d1"])
        proc = _run(["ip", "netns", "exec", probe, tc_path(), "qdisc", "add", "dev", "d0",
                     "root", "netem", "delay", "1ms"], check=False)
        if proc.returncode != 0:
            why = proc.stderr.strip()
            if "qdisc kind is unknown" in why:
                why += " (kernel without sch_netem)"
            return False, f"tc netem refused: {why}"
        return True, ""
    finally:
        _run(["ip", "netns", "del", probe], check=False)


def netns_command(netns: str, argv: list[str]) -> list[str]:
    """``argv`` run inside ``netns``."""
    if netns not in NAMESPACES:
        raise ValueError(f"netns = {netns!r} is not in the topology "
                         f"(allowed: {', '.join(NAMESPACES)})")
    return ["ip", "netns", "exec", netns, *argv]
