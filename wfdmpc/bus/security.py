"""Secure deployments: a deployment CA, one certificate per role, and the router's ACL.

Trust model. Every process joins the bus as a Zenoh *client* of one *router* over mutual TLS
(``tls/<host>:<port>``, both sides present a certificate signed by the deployment CA). The
router enforces an access-control list keyed on the certificate common name (CN) of each
link, so the bus only carries what a role is entitled to publish.

Who may put and subscribe to what comes from the topic table (:mod:`wfdmpc.bus.topics`), per
certificate CN: ``plant``, ``aggregator``, ``reference``, ``launcher``, ``operator``, ``recorder``,
``monitor`` (subscribe only), ``agent-<i>`` (its own turbine's per-turbine keys only) and
``host-<h>`` (an agent host: its own turbines' per-turbine keys and tokens, and its own batch
key ``admm/host/<h>``, nothing of another host's or turbine's). A role
may put the topics it publishes (and its own log/result keys), declare its own liveliness token,
declare subscribers on and be delivered the topics it subscribes to, and watch every token;
everything else is denied (and, with ``--deny-log``, logged by the router): a link with an
unknown CN (signed by the CA, e.g. ``rogue``) can neither publish nor receive; a link whose
certificate is not signed by the CA, or that has none, or plain TCP, cannot even connect. Role
sessions must be clients: peers would mesh directly with each other (gossip) and their direct
links would bypass the router's ACL. The CA's private key is discarded once the certificates
are signed (or kept outside the certificate directory with ``--ca-key-out``): a role that could
read it could mint any other role's certificate.

Certificates use ECDSA P-256 keys (PKCS#8 PEM, mode 0600) made with the ``cryptography``
package in-process (no openssl command line to parse, SANs set without config files).

Command line::

    python -m wfdmpc.bus.security gen-certs DIR --farm F --agents N [--host 127.0.0.1 ...]
                                            [--ca-key-out PATH]
    python -m wfdmpc.bus.security router DIR --listen tls/127.0.0.1:7447 [--no-acl]
    python -m wfdmpc.bus.security acl --farm F --agents N
"""

from __future__ import annotations

import argparse
import datetime as dt
import ipaddress
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wfdmpc.bus.keys import FarmKeys, check_chunk
from wfdmpc.bus.topics import (
    TEXT_SUBSCRIBERS,
    TEXT_TOPICS,
    TOKEN_ROLES,
    published_by,
    subscribed_by,
)
from wfdmpc.bus.zconfig import LOOPBACK, BusSettings

CA_CN = "wfdmpc deployment CA"
ROUTER_CN = "router"
# Every role of the topic table but the turbine roles (agent-<i>) and "tool" (diagnostics run
# on plain buses only) has one certificate of its own.
FIXED_ROLE_CNS = ("plant", "aggregator", "reference", "launcher", "operator", "recorder",
                  "monitor")
MAX_AGENTS = 4096
DEFAULT_DAYS = 365
LEASE_MS = 1000  # docs/design.md §6: a frozen process is declared dead after about a second

# Messages an ACL rule may name in Zenoh 1.x (zenoh's AclMessage).
ACL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
                "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")


# ---- certificates ----------------------------------------------------------------------------
def agent_cn(turbine: int) -> str:
    """CN of turbine ``turbine``'s agent (zero-based, as in the key space)."""
    return f"agent-{turbine}"


# host id → the turbines an agent host holds (one process, several whole agents)
AgentHosts = dict[int, tuple[int, ...]]


def host_cn(host: int) -> str:
    """CN of agent host ``host`` (zero-based)."""
    return f"host-{host}"


def role_cns(n_agents: int, agent_hosts: AgentHosts | None = None) -> tuple[str, ...]:
    """Every role CN of a farm with ``n_agents`` agents (the router's CN excluded); with
    ``agent_hosts`` (host id → its turbines) the hosts' CNs too. Every turbine keeps its own
    ``agent-<i>`` certificate (an agent may also run as a lone process)."""
    _check_agents(n_agents)
    hosts = _check_hosts(agent_hosts or {}, n_agents)
    return (*FIXED_ROLE_CNS, *(agent_cn(i) for i in range(n_agents)),
            *(host_cn(h) for h in sorted(hosts)))


def _check_hosts(agent_hosts: AgentHosts, n_agents: int) -> AgentHosts:
    seen: set[int] = set()
    for h, turbines in agent_hosts.items():
        bad = [t for t in turbines if not 0 <= t < n_agents or t in seen]
        if h < 0 or not turbines or bad:
            raise ValueError(f"agent host {h}: turbines {list(turbines)[:8]} must be distinct, "
                             f"non-empty and within 0..{n_agents - 1}")
        seen.update(turbines)
    return agent_hosts


def _check_agents(n_agents: int) -> int:
    if isinstance(n_agents, bool) or not isinstance(n_agents, int) or not \
            1 <= n_agents <= MAX_AGENTS:
        raise ValueError(f"agents = {n_agents!r} is out of range (allowed: 1..{MAX_AGENTS})")
    return n_agents


def _write_private(path: Path, data: bytes) -> None:
    """Write a private key readable by its owner only (created 0600, never world-readable)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _san(hosts: Sequence[str]) -> list[Any]:
    from cryptography import x509

    names: list[Any] = []
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return names


def _new_ca(name: str, days: int) -> tuple[Any, Any]:
    """A self-signed CA certificate and its private key, in memory only."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])
    now = dt.datetime.now(dt.UTC)
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - dt.timedelta(hours=1))
            .not_valid_after(now + dt.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, key_cert_sign=True, crl_sign=True,
                                         encipher_only=False, decipher_only=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()),
                           critical=False)
            .sign(key, hashes.SHA256()))
    return cert, key


def _pkcs8(key: Any) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def _check_key_outside(key_path: Path, directory: Path) -> Path:
    """The CA key may not go into (or under) the directory the roles read their files from."""
    key_path, directory = Path(key_path).resolve(), Path(directory).resolve()
    if key_path.is_relative_to(directory):
        raise ValueError(f"ca_key_out = {str(key_path)!r} is inside {str(directory)!r}, where "
                         "every role reads its files (allowed: a path outside it)")
    return key_path


def make_ca(directory: str | Path, name: str = CA_CN, days: int = DEFAULT_DAYS,
            key_out: str | Path | None = None) -> Path:
    """Create a self-signed CA: ``ca.pem`` in ``directory``; returns its path.

    The private key is written to ``key_out`` only (0600; it must lie outside ``directory``)
    and is otherwise discarded: whoever can read the key can mint any role's certificate.
    """
    from cryptography.hazmat.primitives import serialization

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    cert, key = _new_ca(name, days)
    if key_out is not None:
        _write_private(_check_key_outside(Path(key_out), out), _pkcs8(key))
    (out / "ca.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return out / "ca.pem"


def _load_ca_key(ca_key: Any) -> Any:
    from cryptography.hazmat.primitives import serialization

    if ca_key is None:
        raise ValueError("ca_key: the CA's private key is required to issue a certificate "
                         "(gen-certs discards it unless --ca-key-out PATH is given)")
    if isinstance(ca_key, str | Path):
        return serialization.load_pem_private_key(Path(ca_key).read_bytes(), None)
    return ca_key


def issue_cert(directory: str | Path, cn: str, hosts: Sequence[str] = (),
               days: int = DEFAULT_DAYS, ca_key: Any = None) -> tuple[Path, Path]:
    """Sign ``<cn>.pem`` / ``<cn>-key.pem`` with the CA (``directory/ca.pem`` and ``ca_key``:
    its private key, an object or a PEM file path); returns (cert, key).

    The certificate is good for both TLS sides (server and client auth); ``hosts`` (IP
    addresses or DNS names) become its subject alternative names, which a connecting client
    checks against the address it dialled — a router's certificate must list them. The CN
    itself is always added as a DNS name.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    out = Path(directory)
    check_chunk(cn, "certificate common name")
    ca_cert = x509.load_pem_x509_certificate((out / "ca.pem").read_bytes())
    signer = _load_ca_key(ca_key)
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)]))
            .issuer_name(ca_cert.subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - dt.timedelta(hours=1))
            .not_valid_after(now + dt.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, key_cert_sign=False,
                                         crl_sign=False, encipher_only=False,
                                         decipher_only=False), critical=True)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                  ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .add_extension(x509.SubjectAlternativeName(_san([cn, *hosts])), critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(
                ca_cert.public_key()), critical=False)  # type: ignore[arg-type]
            .sign(signer, hashes.SHA256()))
    cert_path, key_path = out / f"{cn}.pem", out / f"{cn}-key.pem"
    _write_private(key_path, _pkcs8(key))
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path, key_path


def gen_certs(directory: str | Path, farm: str, n_agents: int,
              hosts: Sequence[str] = (LOOPBACK,), days: int = DEFAULT_DAYS,
              extra_cns: Sequence[str] = (), ca_key_out: str | Path | None = None,
              agent_hosts: AgentHosts | None = None) -> Path:
    """A new CA, the router's certificate (SANs ``hosts``) and every role's, plus configs.

    Writes into ``directory``: ``ca.pem``, ``<cn>.pem``/``<cn>-key.pem`` for ``router`` and
    every CN of :func:`role_cns` (and ``extra_cns``, e.g. a test's ``rogue``), ``acl.json``
    (the router's ``access_control`` block for ``farm``), ``<cn>.bus.json`` (a
    :meth:`BusSettings.from_dict` mapping for each role, connecting to ``tls/<hosts[0]>:7447``)
    and ``router.json5`` (the router's whole Zenoh config, listening there; also usable by
    ``zenohd -c``). The CA's private key lives in memory while the certificates are signed and
    is then discarded — or written to ``ca_key_out``, which must lie outside ``directory``
    (a role that could read it could mint any other role's certificate). Returns ``directory``.
    """
    FarmKeys(farm)
    if not hosts:
        raise ValueError("hosts: at least one address or name of the router is required")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    if ca_key_out is not None:
        _check_key_outside(Path(ca_key_out), out)
    from cryptography.hazmat.primitives import serialization

    ca_cert, ca_key = _new_ca(CA_CN, days)
    (out / "ca.pem").write_bytes(ca_cert.public_bytes(serialization.Encoding.PEM))
    (out / "ca-key.pem").unlink(missing_ok=True)  # a key left by an older gen-certs
    issue_cert(out, ROUTER_CN, hosts, days, ca_key)
    connect = f"tls/{_endpoint_host(hosts[0])}:7447"
    for cn in (*role_cns(n_agents, agent_hosts), *extra_cns):
        issue_cert(out, cn, (), days, ca_key)
        settings = role_bus_dict(out, cn, (connect,))
        (out / f"{cn}.bus.json").write_text(json.dumps(settings, indent=2) + "\n")
    if ca_key_out is not None:
        _write_private(Path(ca_key_out), _pkcs8(ca_key))
    del ca_key  # nothing else holds it: the key is gone with this frame
    (out / "acl.json").write_text(json.dumps(build_acl(farm, n_agents, agent_hosts), indent=2)
                                  + "\n")
    router = router_settings(out, (connect,), out / "acl.json")
    (out / "router.json5").write_text(json.dumps(router.zenoh_dict(), indent=2) + "\n")
    return out


def _endpoint_host(host: str) -> str:
    try:
        return f"[{host}]" if ipaddress.ip_address(host).version == 6 else host
    except ValueError:
        return host


# ---- access control --------------------------------------------------------------------------
def cn_identity(cn: str, n_agents: int, agent_hosts: AgentHosts | None = None
                ) -> tuple[str, tuple[int, ...] | None]:
    """(role of the topic table, turbines it owns or None) of certificate common name ``cn``."""
    if cn.startswith("host-"):
        tail = cn.removeprefix("host-")
        hosts = agent_hosts or {}
        if not tail.isdigit() or int(tail) not in hosts:
            raise ValueError(f"CN {cn!r}: no such agent host (allowed: "
                             f"{', '.join(host_cn(h) for h in sorted(hosts)) or 'none'})")
        return "host", tuple(hosts[int(tail)])
    if cn.startswith("agent-"):
        tail = cn.removeprefix("agent-")
        if not tail.isdigit() or str(int(tail)) != tail or not 0 <= int(tail) < n_agents:
            raise ValueError(f"CN {cn!r}: turbine {tail!r} is out of range "
                             f"(allowed: agent-0..agent-{n_agents - 1})")
        return "agent", (int(tail),)
    if cn not in FIXED_ROLE_CNS:
        raise ValueError(f"CN {cn!r} is not a role (allowed: {', '.join(FIXED_ROLE_CNS)}, "
                         "agent-<i>)")
    return cn, None


def acl_rights(keys: FarmKeys, cn: str, n_agents: int,
               agent_hosts: AgentHosts | None = None) -> dict[str, list[str]]:
    """What ``cn`` may do, from the topic table: key expressions per right.

    ``put``: the topics its role publishes (a turbine role: its own turbines' keys only), plus
    its own role's log/result keys; ``match``: the whole of the topics it publishes, on which it
    may see others' subscriber declarations (a subscriber declares ``plant/setpoint/*``, which
    Zenoh only passes to a publisher entitled to that whole expression: without it the
    publisher would never see a match); ``token``: its own liveliness token; ``subscribe``: the
    topics its role subscribes to (declared and delivered), plus every log/result for the roles
    that read them. Every member may watch liveliness (``alive/**``).
    """
    role, turbines = cn_identity(cn, n_agents, agent_hosts)
    host = int(cn.removeprefix("host-")) if role == "host" else None
    p = keys.prefix
    puts = [sel for t in published_by(role)
            for sel in keys.topic_selectors(t.name, turbines, host)]
    match = [keys.topic_all(t.name) for t in published_by(role)]
    subs = [sel for t in subscribed_by(role)
            for sel in keys.topic_selectors(t.name, turbines, host)]
    own = "*" if turbines is None else None
    if role != "monitor":  # the monitor publishes nothing, not even logs
        ids = [own] if own else [cn.removeprefix("host-")] if role == "host" else \
            [str(i) for i in turbines or ()]
        puts += [f"{p}/{name}/{role}/{i}" for name in TEXT_TOPICS for i in ids]
        match += [f"{p}/{name}/{role}/*" for name in TEXT_TOPICS]
        if role == "host":  # its agents speak as agent i (their own log/result keys)
            puts += [f"{p}/{name}/agent/{i}" for name in TEXT_TOPICS for i in turbines or ()]
            match += [f"{p}/{name}/agent/*" for name in TEXT_TOPICS]
    if role in TEXT_SUBSCRIBERS:
        subs += [f"{p}/{name}/**" for name in TEXT_TOPICS]
    tokens = [] if role not in TOKEN_ROLES else (
        [keys.alive_all(role)] if turbines is None else [keys.alive("agent", i) for i in turbines])
    if role == "host":  # its own token and its agents' (each agent is seen alive on its own)
        tokens.insert(0, keys.alive("host", cn.removeprefix("host-")))
    return {"put": puts, "match": match, "token": tokens, "subscribe": subs}


def build_acl(farm: str, n_agents: int, agent_hosts: AgentHosts | None = None
              ) -> dict[str, Any]:
    """The router's ``access_control`` block: default deny, one subject and policy per CN.

    Per CN (Zenoh matches subjects on the TLS peer's certificate CN): ``put-<cn>`` (ingress
    puts on what it publishes), ``pubmatch-<cn>`` (egress subscriber declarations on those keys,
    so its publishers see that someone listens), ``token-<cn>`` (its own liveliness token),
    ``sub-<cn>`` (ingress subscriber declarations and egress puts on what it subscribes to:
    nothing else is delivered to it) and the shared ``liveliness`` rule (watch alive/**).
    """
    keys = FarmKeys(farm)
    alive = [keys.alive_all()]
    rules: list[dict[str, Any]] = [
        {"id": "liveliness", "permission": "allow", "flows": ["ingress"],
         "messages": ["declare_liveliness_subscriber", "liveliness_query"], "key_exprs": alive},
        {"id": "liveliness-receive", "permission": "allow", "flows": ["egress"],
         "messages": ["liveliness_token", "reply"], "key_exprs": alive},
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for cn in role_cns(n_agents, agent_hosts):
        rights = acl_rights(keys, cn, n_agents, agent_hosts)
        own: list[str] = ["liveliness", "liveliness-receive"]
        candidates = [
            (f"put-{cn}", ["ingress"], ["put"], rights["put"]),
            (f"pubmatch-{cn}", ["egress"], ["declare_subscriber"], rights["match"]),
            (f"token-{cn}", ["ingress"], ["liveliness_token"], rights["token"]),
            (f"sub-{cn}", ["ingress"], ["declare_subscriber"], rights["subscribe"]),
            (f"deliver-{cn}", ["egress"], ["put"], rights["subscribe"]),
        ]
        for rule_id, flows, messages, key_exprs in candidates:
            if key_exprs:  # Zenoh refuses a rule without key expressions
                rules.append({"id": rule_id, "permission": "allow", "flows": flows,
                              "messages": messages, "key_exprs": key_exprs})
                own.append(rule_id)
        subjects.append({"id": f"cn-{cn}", "cert_common_names": [cn]})
        policies.append({"id": f"policy-{cn}", "subjects": [f"cn-{cn}"], "rules": own})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}


# ---- Zenoh configurations --------------------------------------------------------------------
def router_settings(cert_dir: str | Path, listen: Sequence[str],
                    acl_file: str | Path | None) -> BusSettings:
    """A TLS-only router with mutual TLS and the ACL in ``acl_file`` (None: no access control).

    Gossip is off (the roles are clients: there is nothing to discover) and links close when
    a certificate expires.
    """
    d = Path(cert_dir)
    if not listen:
        raise ValueError("listen: the router needs at least one tls/<host>:<port> endpoint")
    return BusSettings(
        mode="router", listen=tuple(listen), gossip_scouting=False, lease_ms=LEASE_MS,
        link_protocols=("tls",), tls_root_ca_certificate=str(d / "ca.pem"),
        tls_listen_certificate=str(d / f"{ROUTER_CN}.pem"),
        tls_listen_private_key=str(d / f"{ROUTER_CN}-key.pem"), tls_enable_mtls=True,
        tls_close_link_on_expiration=True,
        access_control_file=None if acl_file is None else str(acl_file))


def role_bus_dict(cert_dir: str | Path, cn: str, connect: Sequence[str]) -> dict[str, Any]:
    """:meth:`BusSettings.from_dict` mapping of a role client with certificate ``cn``."""
    d = Path(cert_dir)
    return {"mode": "client", "connect": list(connect), "link_protocols": ["tls"],
            "tls_root_ca_certificate": str(d / "ca.pem"),
            "tls_connect_certificate": str(d / f"{cn}.pem"),
            "tls_connect_private_key": str(d / f"{cn}-key.pem"),
            "tls_enable_mtls": True, "lease_ms": LEASE_MS}


def role_settings(cert_dir: str | Path, cn: str, connect: Sequence[str]) -> BusSettings:
    """BusSettings of a role process: a TLS client of the router(s) at ``connect``."""
    return BusSettings.from_dict(role_bus_dict(cert_dir, cn, connect))


# ---- router process --------------------------------------------------------------------------
def run_router(settings: BusSettings, deny_log: str | Path | None = None) -> None:
    """Open a router session; print ``READY <zid> router listening on …``; serve until SIGTERM
    or SIGINT; with ``deny_log``, every ACL denial is kept there (:mod:`wfdmpc.bus.acl_log`).
    The one router runner (``wfdmpc router`` and ``python -m wfdmpc.bus.security router`` both
    end here)."""
    import zenoh

    from wfdmpc.bus.acl_log import DenialLog

    if deny_log is not None and settings.access_control_file is None:
        raise ValueError("router: a deny log needs an ACL (--secure DIR or --acl FILE)")
    # The denial log's helper process is started first: it must not inherit the blocked mask.
    denials = DenialLog(deny_log) if deny_log is not None else None
    if denials is not None:
        denials.start()
    try:
        # Block the signals first so they wait for sigwait instead of killing the process
        # mid-open.
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})
        session = zenoh.open(settings.to_zenoh())
        try:
            print(f"READY {session.info.zid()} router listening on "
                  f"{', '.join(settings.listen)}", flush=True)
            signal.sigwait({signal.SIGTERM, signal.SIGINT})
        finally:
            session.close()
    finally:
        if denials is not None:
            denials.close()


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m wfdmpc.bus.security", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("gen-certs", help="CA, router and role certificates, ACL, configs")
    gen.add_argument("dir")
    gen.add_argument("--farm", required=True)
    gen.add_argument("--agents", type=int, required=True)
    gen.add_argument("--host", action="append", default=None,
                     help=f"router address or name for its certificate (repeatable; "
                          f"default {LOOPBACK})")
    gen.add_argument("--days", type=int, default=DEFAULT_DAYS)
    gen.add_argument("--extra-cn", action="append", default=[],
                     help="issue an extra certificate with this CN (it gets no rights)")
    gen.add_argument("--ca-key-out", type=Path, default=None,
                     help="keep the CA's private key in this file (outside DIR); default: "
                          "the key is discarded once the certificates are signed")
    run = sub.add_parser("router", help="serve a TLS router with DIR/acl.json")
    run.add_argument("dir", help="directory written by gen-certs")
    run.add_argument("--listen", action="append", required=True, help="tls/<host>:<port>")
    run.add_argument("--no-acl", action="store_true", help="TLS only, no access control")
    run.add_argument("--deny-log", type=Path, default=None,
                     help="keep every ACL denial in this file (JSON lines with counts)")
    acl = sub.add_parser("acl", help="print the router's access_control block as JSON")
    acl.add_argument("--farm", required=True)
    acl.add_argument("--agents", type=int, required=True)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "gen-certs":
            out = gen_certs(args.dir, args.farm, args.agents, tuple(args.host or (LOOPBACK,)),
                            args.days, tuple(args.extra_cn), args.ca_key_out)
            kept = f"; CA key in {args.ca_key_out}" if args.ca_key_out else \
                "; CA key discarded"
            print(f"wrote CA, router and {len(role_cns(args.agents))} role certificates, "
                  f"acl.json, router.json5 and <cn>.bus.json to {out}{kept}")
        elif args.command == "acl":
            print(json.dumps(build_acl(args.farm, args.agents), indent=2))
        else:
            acl_file = None if args.no_acl else Path(args.dir) / "acl.json"
            run_router(router_settings(args.dir, tuple(args.listen), acl_file), args.deny_log)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
