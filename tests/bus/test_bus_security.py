"""Secure bus: certificates, the per-CN ACL, and a real mutual-TLS router process.

The router runs in its own process (``python -m wfdmpc.bus.security router``); the role
sessions are real Zenoh clients in this process, each with its own certificate. Attacks are
sent as *valid* messages, so only TLS or the ACL can stop them; a run with the ACL switched
off shows the same attack getting through (so the zero-accepted checks can fail).
"""

from __future__ import annotations

import dataclasses
import json
import os
import select
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from bus_samples import LIMITS, N_TURBINES, sample_messages
from cryptography import x509
from cryptography.x509.oid import NameOID

from wfdmpc.bus import FarmKeys, Kind, Message, encode
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.security import (
    build_acl,
    gen_certs,
    issue_cert,
    make_ca,
    role_cns,
    role_settings,
    router_settings,
)
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

FARM = "sec"
KEYS = FarmKeys(FARM)
N_AGENTS = N_TURBINES
SAMPLES = sample_messages()  # one valid message per kind
WAIT_S = 10.0  # generous bound for a shared machine; nothing asserts on time
GRACE_S = 0.5  # after the last legit message: time for any straggling forbidden one to land
N_EACH = 10  # messages per (sender, key) pair


def _cn(cert_path: Path) -> str:
    cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    return str(cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value)


# ---- certificates ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("certs")
    gen_certs(d, FARM, N_AGENTS, hosts=("127.0.0.1", "10.77.0.1", "router.lan"),
              extra_cns=("rogue",))
    return d


@pytest.fixture(scope="module")
def other_ca(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Another CA that issues a certificate with a legitimate-looking CN."""
    d = tmp_path_factory.mktemp("other-ca")
    key = tmp_path_factory.mktemp("other-ca-key") / "ca-key.pem"
    make_ca(d, name="not the deployment CA", key_out=key)
    issue_cert(d, "agent-0", ca_key=key)
    return d


def test_role_certificates_are_signed_by_the_ca_and_keys_private(certs: Path,
                                                                 other_ca: Path) -> None:
    ca = x509.load_pem_x509_certificate((certs / "ca.pem").read_bytes())
    for cn in ("router", *role_cns(N_AGENTS), "rogue"):
        cert = x509.load_pem_x509_certificate((certs / f"{cn}.pem").read_bytes())
        cert.verify_directly_issued_by(ca)  # raises if the signature is not the CA's
        assert _cn(certs / f"{cn}.pem") == cn
        assert os.stat(certs / f"{cn}-key.pem").st_mode & 0o077 == 0, cn
    _assert_no_ca_key(certs, ca)
    san = x509.load_pem_x509_certificate((certs / "router.pem").read_bytes()).extensions \
        .get_extension_for_class(x509.SubjectAlternativeName).value
    assert {str(a) for a in san.get_values_for_type(x509.IPAddress)} == {"127.0.0.1",
                                                                          "10.77.0.1"}
    assert set(san.get_values_for_type(x509.DNSName)) == {"router", "router.lan"}
    foreign = x509.load_pem_x509_certificate((other_ca / "agent-0.pem").read_bytes())
    with pytest.raises(Exception):  # noqa: B017 - any signature failure type will do
        foreign.verify_directly_issued_by(ca)


def _assert_no_ca_key(directory: Path, ca: x509.Certificate) -> None:
    """No file under ``directory`` holds the CA's private key (every private key there is
    loaded and its public half compared with the CA certificate's)."""
    from cryptography.hazmat.primitives import serialization

    ca_public = ca.public_key().public_bytes(serialization.Encoding.DER,
                                             serialization.PublicFormat.SubjectPublicKeyInfo)
    n_keys = 0
    for path in directory.rglob("*"):
        if not path.is_file() or b"PRIVATE KEY" not in path.read_bytes():
            continue
        key = serialization.load_pem_private_key(path.read_bytes(), None)
        n_keys += 1
        assert key.public_key().public_bytes(
            serialization.Encoding.DER,
            serialization.PublicFormat.SubjectPublicKeyInfo) != ca_public, path
    assert n_keys >= 2  # the router's and the roles' keys were looked at


def test_the_ca_key_is_discarded_or_kept_outside_only(tmp_path: Path) -> None:
    d = gen_certs(tmp_path / "certs", FARM, 2, ca_key_out=tmp_path / "offline" / "ca-key.pem")
    assert not (d / "ca-key.pem").exists()
    kept = tmp_path / "offline" / "ca-key.pem"
    assert os.stat(kept).st_mode & 0o077 == 0
    issue_cert(d, "agent-1", ca_key=kept)  # the kept key can still issue (a replacement)
    ca = x509.load_pem_x509_certificate((d / "ca.pem").read_bytes())
    x509.load_pem_x509_certificate((d / "agent-1.pem").read_bytes()).verify_directly_issued_by(ca)
    with pytest.raises(ValueError, match="ca_key_out"):
        gen_certs(tmp_path / "again", FARM, 2, ca_key_out=tmp_path / "again" / "ca-key.pem")
    with pytest.raises(ValueError, match="ca_key"):
        issue_cert(d, "agent-0")


def test_role_configs_written_by_gen_certs_load(certs: Path) -> None:
    for cn in role_cns(N_AGENTS):
        s = BusSettings.from_dict(json.loads((certs / f"{cn}.bus.json").read_text()))
        assert s.mode == "client" and s.link_protocols == ("tls",) and s.tls_enable_mtls
        assert s.connect == ("tls/127.0.0.1:7447",)
        assert s.tls_connect_certificate == str(certs / f"{cn}.pem")
    router = json.loads((certs / "router.json5").read_text())
    # Zenoh reads subjects back with its other subject fields (interfaces, usernames,
    # link_protocols, zids) as null: the same ACL.
    for subject in router["access_control"]["subjects"]:
        for name in [k for k, v in subject.items() if v is None]:
            del subject[name]
    assert router["access_control"] == json.loads((certs / "acl.json").read_text())
    assert router["transport"]["link"]["protocols"] == ["tls"]
    assert router["transport"]["link"]["tls"]["enable_mtls"] is True


# ---- the ACL, checked key by key against an independent table ---------------------------------
def _acl_allows(acl: dict, cn: str, message: str, flow: str, key: str) -> bool:
    """Zenoh's decision for one message (default deny, allow rules of cn's policies)."""
    subjects = {s["id"] for s in acl["subjects"] if cn in s.get("cert_common_names", [])}
    rule_ids = {r for p in acl["policies"] if subjects & set(p["subjects"]) for r in p["rules"]}
    for rule in acl["rules"]:
        if (rule["id"] in rule_ids and message in rule["messages"] and flow in rule["flows"]
                and any(zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key))
                        for k in rule["key_exprs"])):
            assert rule["permission"] == "allow"
            return True
    return acl["default_permission"] == "allow"


def test_acl_put_rights_match_the_role_table() -> None:
    acl = build_acl(FARM, N_AGENTS)
    assert acl["default_permission"] == "deny"
    p = KEYS.prefix
    # (cn, key) -> may put; written out by hand from the role table.
    expected = {
        ("agent-1", f"{p}/plant/setpoint/1"): True,
        ("agent-1", f"{p}/admm/iterate/1"): True,
        ("agent-1", f"{p}/agent/stepdata/1"): True,
        ("agent-1", f"{p}/plant/setpoint/0"): False,  # another turbine's setpoint
        ("agent-1", f"{p}/admm/iterate/2"): False,
        ("agent-1", f"{p}/admm/broadcast"): False,
        ("agent-1", f"{p}/plant/meas/1"): False,
        ("agent-1", f"{p}/control"): False,  # only the launcher or an operator may abort
        ("agent-1", f"{p}/plant/step"): False,
        ("agent-1", f"{p}/plant/end"): False,
        ("aggregator", f"{p}/admm/broadcast"): True,
        ("aggregator", f"{p}/plant/setpoint/2"): False,  # no central controller role
        ("aggregator", f"{p}/admm/iterate/0"): False,
        ("aggregator", f"{p}/verify"): True,
        ("plant", f"{p}/plant/meas/2"): True,
        ("plant", f"{p}/plant/setpoint/0"): False,
        ("plant", f"{p}/admm/iterate/0"): False,
        ("plant", f"{p}/admm/broadcast"): False,
        ("plant", f"{p}/plant/step"): True,
        ("plant", f"{p}/plant/end"): True,
        ("plant", f"{p}/control"): False,
        ("reference", f"{p}/control"): False,
        ("operator", f"{p}/control"): True,
        ("monitor", f"{p}/control"): False,
        ("monitor", f"{p}/log/monitor/x"): False,  # the monitor publishes nothing
        ("launcher", f"{p}/fault"): True,
        ("reference", f"{p}/reference"): True,
        ("reference", f"{p}/plant/setpoint/0"): False,
        ("recorder", f"{p}/log/recorder/main"): True,
        ("recorder", f"{p}/control"): False,
        ("launcher", f"{p}/control"): True,
        ("launcher", f"{p}/log/plant/main"): False,  # logs only under its own role
        ("rogue", f"{p}/plant/setpoint/0"): False,
        ("rogue", f"{p}/log/rogue/x"): False,
        ("agent-0", "wfdmpc/otherfarm/plant/setpoint/0"): False,
    }
    for (cn, key), allowed in expected.items():
        assert _acl_allows(acl, cn, "put", "ingress", key) is allowed, (cn, key)
    # subscribe rights: (cn, selector) -> may declare and be delivered; by hand from the table
    subscribe = {
        ("plant", f"{p}/plant/setpoint/*"): True,
        ("plant", f"{p}/admm/done"): True,
        ("plant", f"{p}/control"): True,
        ("plant", f"{p}/admm/iterate/*"): False,
        ("aggregator", f"{p}/admm/iterate/*"): True,
        ("aggregator", f"{p}/plant/meas/*"): True,
        ("aggregator", f"{p}/plant/end"): True,
        ("aggregator", f"{p}/plant/setpoint/*"): False,
        ("agent-1", f"{p}/plant/meas/1"): True,
        ("agent-1", f"{p}/plant/meas/0"): False,  # another turbine's measurement
        ("agent-1", f"{p}/plant/meas/*"): False,
        ("agent-1", f"{p}/admm/broadcast"): True,
        ("agent-1", f"{p}/admm/iterate/0"): False,  # nor can it read the others' iterates
        ("agent-1", f"{p}/verify"): False,
        ("reference", f"{p}/plant/step"): True,
        ("reference", f"{p}/plant/setpoint/*"): False,
        ("monitor", f"{p}/verify"): True,
        ("monitor", f"{p}/fault"): True,
        ("monitor", f"{p}/admm/iterate/*"): False,
        ("launcher", f"{p}/plant/step"): True,
        ("rogue", f"{p}/plant/setpoint/0"): False,
        ("rogue", f"{p}/**"): False,
    }
    for (cn, sel), allowed in subscribe.items():
        assert _acl_allows(acl, cn, "declare_subscriber", "ingress", sel) is allowed, (cn, sel)
        assert _acl_allows(acl, cn, "put", "egress", sel) is allowed, (cn, sel)
    assert not _acl_allows(acl, "rogue", "put", "egress", f"{p}/plant/setpoint/0")
    assert not _acl_allows(acl, "rogue", "declare_subscriber", "ingress", f"{p}/**")
    assert _acl_allows(acl, "agent-2", "liveliness_token", "ingress", f"{p}/alive/agent/2")
    assert not _acl_allows(acl, "agent-2", "liveliness_token", "ingress", f"{p}/alive/agent/1")


def test_an_agent_hosts_certificate_may_speak_for_its_own_turbines_only() -> None:
    hosts = {0: (0, 1), 1: (2, 3)}
    acl = build_acl(FARM, 4, hosts)
    p = KEYS.prefix
    assert "host-0" in role_cns(4, hosts) and "agent-3" in role_cns(4, hosts)
    for key, allowed in ((f"{p}/plant/setpoint/1", True), (f"{p}/admm/iterate/0", True),
                         (f"{p}/admm/host/0", True), (f"{p}/plant/setpoint/host/0", True),
                         (f"{p}/plant/setpoint/host/1", False), (f"{p}/plant/setpoint/2", False),
                         (f"{p}/agent/stepdata/host/0", True),
                         (f"{p}/agent/stepdata/host/1", False),
                         (f"{p}/admm/iterate/3", False), (f"{p}/admm/host/1", False),
                         (f"{p}/admm/broadcast", False)):
        assert _acl_allows(acl, "host-0", "put", "ingress", key) is allowed, key
    assert _acl_allows(acl, "host-1", "liveliness_token", "ingress", f"{p}/alive/agent/3")
    assert not _acl_allows(acl, "host-1", "liveliness_token", "ingress", f"{p}/alive/agent/0")
    # its turbines' measurements in one message: only its own, and only the plant puts them
    for cn, key, allowed in (("host-0", f"{p}/plant/meas/host/0", True),
                             ("host-0", f"{p}/plant/meas/host/1", False),
                             ("host-0", f"{p}/plant/meas/host/*", False),
                             ("host-1", f"{p}/plant/meas/host/1", True),
                             ("aggregator", f"{p}/plant/meas/host/*", True),
                             ("agent-3", f"{p}/plant/meas/host/1", False)):
        for message, flow in (("declare_subscriber", "ingress"), ("put", "egress")):
            assert _acl_allows(acl, cn, message, flow, key) is allowed, (cn, key, message)
    assert _acl_allows(acl, "plant", "put", "ingress", f"{p}/plant/meas/host/1")
    assert not _acl_allows(acl, "host-0", "put", "ingress", f"{p}/plant/meas/host/0")
    with pytest.raises(ValueError, match="agent host 1"):
        build_acl(FARM, 4, {0: (0, 1), 1: (1, 2)})  # a turbine in two hosts


def test_bad_arguments_name_the_field(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="agents"):
        build_acl(FARM, 0)
    with pytest.raises(ValueError, match="farm"):
        build_acl("a/b", 2)
    with pytest.raises(ValueError, match="hosts"):
        gen_certs(tmp_path, FARM, 2, hosts=())
    with pytest.raises(ValueError, match=r"link_protocols"):
        BusSettings(mode="router", listen=("tcp/127.0.0.1:7447",), link_protocols=("tls",))
    with pytest.raises(ValueError, match=r"link_protocols\[0\]"):
        BusSettings(link_protocols=("http",))
    with pytest.raises(ValueError, match="access_control_file"):
        BusSettings(access_control_file=str(tmp_path / "missing.json"))


def test_client_settings_open_no_listener() -> None:
    config = BusSettings(mode="client", connect=("tls/127.0.0.1:7447",)).to_zenoh()
    assert json.loads(config.get_json("listen/endpoints")) == []
    assert json.loads(BusSettings().to_zenoh().get_json("listen/endpoints")) == [
        "tcp/127.0.0.1:0"]  # peers keep their loopback listener


# ---- a real router process ---------------------------------------------------------------------
def _start_router(certs: Path, endpoint: str, acl: bool) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "wfdmpc.bus.security", "router", str(certs),
           "--listen", endpoint, *([] if acl else ["--no-acl"])]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], WAIT_S)
    line = proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
    if not line.startswith("READY"):
        proc.kill()
        _, err = proc.communicate(timeout=WAIT_S)
        raise AssertionError(f"router did not start: {line!r} {err[-2000:]}")
    return proc


def _stop(proc: subprocess.Popen[str]) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=WAIT_S)


@pytest.fixture(params=[True, False], ids=["acl", "no-acl"])
def router(request: pytest.FixtureRequest, certs: Path) -> Iterator[tuple[str, bool]]:
    endpoint = f"tls/127.0.0.1:{free_loopback_port()}"
    proc = _start_router(certs, endpoint, acl=request.param)
    try:
        yield endpoint, request.param
    finally:
        _stop(proc)


def _setpoint(turbine: int, step: int) -> Message:
    return dataclasses.replace(SAMPLES[Kind.SETPOINT], turbine=turbine, step=step)


def _iterate(turbine: int, step: int) -> Message:
    return dataclasses.replace(SAMPLES[Kind.ADMM_ITERATE], turbine=turbine, step=step)


def _broadcast(step: int) -> Message:
    return dataclasses.replace(SAMPLES[Kind.ADMM_BROADCAST], step=step)


def _collect(bus: Endpoint, want: dict[str, int], timeout_s: float) -> dict[str, list[int]]:
    """Steps received per key until every key of ``want`` has its count (or timeout), then
    GRACE_S more of draining."""
    got: dict[str, list[int]] = {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(len(got.get(k, [])) < n for k, n in want.items()):
        event = bus.recv(timeout_s=0.05)
        if isinstance(event, Received):
            got.setdefault(event.key, []).append(event.message.step)
    end = time.monotonic() + GRACE_S
    while time.monotonic() < end:
        event = bus.recv(timeout_s=0.05)
        if isinstance(event, Received):
            got.setdefault(event.key, []).append(event.message.step)
    return got


def test_only_entitled_roles_reach_setpoints_and_admm(router: tuple[str, bool],
                                                      certs: Path) -> None:
    """(a) legit traffic flows; (c) valid certificates with the wrong role inject nothing."""
    endpoint, acl_on = router
    opened: list[Endpoint] = []

    def open_role(cn: str, role: str, ident: str | int) -> Endpoint:
        bus = Endpoint(role_settings(certs, cn, (endpoint,)), KEYS, role, ident, LIMITS)
        opened.append(bus)
        return bus

    try:
        plant = open_role("plant", "plant", "main")
        aggregator = open_role("aggregator", "aggregator", "main")
        agent0 = open_role("agent-0", "agent", 0)
        agent1 = open_role("agent-1", "agent", 1)
        rogue = open_role("rogue", "agent", 2)  # CA-signed, but no role in the ACL
        # A second plant session: a session's own puts reach its own subscribers inside the
        # session (no router involved), so the attacker must not be the subscriber itself.
        plant_cert = open_role("plant", "plant", "other")
        plant.subscribe(KEYS.setpoints(), Kind.SETPOINT)
        aggregator.subscribe(KEYS.admm_iterates(), Kind.ADMM_ITERATE)
        agent0.subscribe(KEYS.admm_broadcast(), Kind.ADMM_BROADCAST)
        rogue.subscribe(KEYS.setpoints(), Kind.SETPOINT)
        assert agent0.wait_subscribers(KEYS.setpoint(0), WAIT_S)
        assert agent0.wait_subscribers(KEYS.admm_iterate(0), WAIT_S)
        assert aggregator.wait_subscribers(KEYS.admm_broadcast(), WAIT_S)
        # a publisher of setpoints sees the plant's subscription (its puts do go out) ...
        assert agent1.wait_subscribers(KEYS.setpoint(0), WAIT_S)
        # ... a role that publishes none does not even learn, with the ACL, that someone listens
        assert plant_cert.wait_subscribers(KEYS.setpoint(0), GRACE_S if acl_on else WAIT_S) \
            is not acl_on
        # The attacks first: steps 1000+ mark forbidden messages.
        for k in range(N_EACH):
            for turbine in (0, 1, 2):
                rogue.publish_bytes(KEYS.setpoint(turbine), encode(_setpoint(turbine, 1000 + k)))
            rogue.publish_bytes(KEYS.admm_iterate(0), encode(_iterate(0, 1000 + k)))
            rogue.publish_bytes(KEYS.admm_broadcast(), encode(_broadcast(1000 + k)))
            plant_cert.publish(KEYS.setpoint(0), _setpoint(0, 2000 + k))
            plant_cert.publish(KEYS.admm_iterate(0), _iterate(0, 2000 + k))
            agent1.publish(KEYS.setpoint(0), _setpoint(0, 3000 + k))  # another turbine's key
            agent1.publish(KEYS.admm_iterate(0), _iterate(0, 3000 + k))
            agent1.publish(KEYS.admm_broadcast(), _broadcast(3000 + k))
        # Then the legit traffic (steps 0..N_EACH-1).
        for k in range(N_EACH):
            agent0.publish(KEYS.setpoint(0), _setpoint(0, k))
            agent0.publish(KEYS.admm_iterate(0), _iterate(0, k))
            agent1.publish(KEYS.setpoint(1), _setpoint(1, k))
            aggregator.publish(KEYS.admm_broadcast(), _broadcast(k))
        legit = list(range(N_EACH))
        if acl_on:
            at_plant = _collect(plant, {KEYS.setpoint(0): N_EACH, KEYS.setpoint(1): N_EACH},
                                WAIT_S)
            at_agg = _collect(aggregator, {KEYS.admm_iterate(0): N_EACH}, WAIT_S)
            at_agent = _collect(agent0, {KEYS.admm_broadcast(): N_EACH}, WAIT_S)
            assert at_plant == {KEYS.setpoint(0): legit, KEYS.setpoint(1): legit}
            assert at_agg == {KEYS.admm_iterate(0): legit}
            assert at_agent == {KEYS.admm_broadcast(): legit}
            # Nor can the rogue read: all it has is its own puts, delivered inside its session.
            at_rogue = _collect(rogue, {}, 0.0)
            assert {s for steps in at_rogue.values() for s in steps} == set(
                range(1000, 1000 + N_EACH))
            assert ("agent", "2") not in plant.alive_peers()  # its token was refused too
            assert plant.counters().n_bad == 0
        else:  # the same attack without the ACL: everything arrives, so the test above bites
            at_plant = _collect(plant, {KEYS.setpoint(0): 4 * N_EACH,
                                        KEYS.setpoint(1): 2 * N_EACH,
                                        KEYS.setpoint(2): N_EACH}, WAIT_S)
            assert sorted(at_plant[KEYS.setpoint(0)]) == [
                *legit, *range(1000, 1000 + N_EACH), *range(2000, 2000 + N_EACH),
                *range(3000, 3000 + N_EACH)]
            at_agg = _collect(aggregator, {KEYS.admm_iterate(0): 4 * N_EACH}, WAIT_S)
            assert len(at_agg[KEYS.admm_iterate(0)]) == 4 * N_EACH
            assert ("agent", "2") in plant.alive_peers()
    finally:
        for bus in reversed(opened):
            bus.close()


def test_untrusted_or_plain_sessions_cannot_connect(certs: Path, other_ca: Path) -> None:
    """(b) a certificate from another CA, (b') no certificate, (d) plain TCP: no session."""
    endpoint = f"tls/127.0.0.1:{free_loopback_port()}"
    proc = _start_router(certs, endpoint, acl=True)
    opened: list[Endpoint] = []
    try:
        plant = Endpoint(role_settings(certs, "plant", (endpoint,)), KEYS, "plant", "main",
                         LIMITS)
        opened.append(plant)
        plant.subscribe(KEYS.setpoints(), Kind.SETPOINT)
        tcp = endpoint.replace("tls/", "tcp/")
        refused = {
            "other CA": role_settings(other_ca, "agent-0", (endpoint,)),
            "other CA, trusting the real CA": BusSettings(
                mode="client", connect=(endpoint,), tls_root_ca_certificate=str(certs / "ca.pem"),
                tls_connect_certificate=str(other_ca / "agent-0.pem"),
                tls_connect_private_key=str(other_ca / "agent-0-key.pem"), tls_enable_mtls=True),
            "no client certificate": BusSettings(
                mode="client", connect=(endpoint,), tls_root_ca_certificate=str(certs / "ca.pem")),
            "plain tcp": BusSettings(mode="client", connect=(tcp,)),
        }
        for what, settings in refused.items():
            try:
                zenoh.open(settings.to_zenoh()).close()
            except zenoh.ZError as err:
                assert "Unable to connect" in str(err), (what, err)
            else:
                pytest.fail(f"{what}: the session opened")
        # A peer does not fail at open; it just never gets a session, so nothing it sends lands.
        peer = Endpoint(BusSettings(mode="peer", connect=(tcp,)), KEYS, "agent", 0, LIMITS)
        opened.append(peer)
        for k in range(N_EACH):
            peer.publish(KEYS.setpoint(0), _setpoint(0, 1000 + k))
        legit = Endpoint(role_settings(certs, "agent-0", (endpoint,)), KEYS, "agent", 0, LIMITS)
        opened.append(legit)
        assert legit.wait_subscribers(KEYS.setpoint(0), WAIT_S)
        for k in range(N_EACH):
            legit.publish(KEYS.setpoint(0), _setpoint(0, k))
        got = _collect(plant, {KEYS.setpoint(0): N_EACH}, WAIT_S)
        assert got == {KEYS.setpoint(0): list(range(N_EACH))}
    finally:
        for bus in reversed(opened):
            bus.close()
        _stop(proc)


def test_router_settings_refuse_plain_listeners(certs: Path) -> None:
    with pytest.raises(ValueError, match="link_protocols"):
        router_settings(certs, ("tcp/127.0.0.1:7447",), None)
    with pytest.raises(ValueError, match="listen"):
        router_settings(certs, (), None)
