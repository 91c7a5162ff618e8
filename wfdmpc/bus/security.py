"""Secure deployments: a deployment CA, one certificate per role, and the router's ACL.

Trust model. Every process joins the bus as a Zenoh *client* of one *router* over mutual TLS
(``tls/<host>:<port>``, both sides present a certificate signed by the deployment CA). The
router enforces an access-control list keyed on the certificate common name (CN) of each
link, so the bus only carries what a role is entitled to publish:

=================  ==========================================================================
CN                 may put (below ``wfdmpc/<farm>/``) — and declare its own ``alive`` token
=================  ==========================================================================
``plant``          ``plant/meas/*``, ``control``
``agent-<i>``      ``plant/setpoint/<i>``, ``agent/stepdata/<i>``, ``admm/iterate/<i>``,
                   ``control`` (READY); only its own turbine ``i``
``host-<h>``       an agent host: what ``agent-<i>`` may for each of *its own* turbines ``i``
                   (their ``alive/agent/<i>`` tokens too), and ``admm/host/<h>``
``aggregator``     ``admm/broadcast``, ``verify``, ``plant/setpoint/*`` (central controller)
``reference``      ``reference``, ``control``
``launcher``       ``control``
``recorder``       (nothing but logs)
=================  ==========================================================================

and every role may put ``log/<role>/<id>`` and ``result/<role>/<id>`` of its own role. Any
member may subscribe to (and is delivered) everything of its farm. Everything else is denied:
a link with an unknown CN (signed by the CA, e.g. ``rogue``) can neither publish nor receive;
a link whose certificate is not signed by the CA, or that has none, or plain TCP, cannot even
connect. Role sessions must be clients: peers would mesh directly with each other (gossip)
and their direct links would bypass the router's ACL.

Certificates use ECDSA P-256 keys (PKCS#8 PEM, mode 0600) made with the ``cryptography``
package in-process (no openssl command line to parse, SANs set without config files).

Command line::

    python -m wfdmpc.bus.security gen-certs DIR --farm F --agents N [--host 127.0.0.1 ...]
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
from wfdmpc.bus.zconfig import LOOPBACK, BusSettings

CA_CN = "wfdmpc deployment CA"
ROUTER_CN = "router"
FIXED_ROLE_CNS = ("plant", "aggregator", "reference", "launcher", "recorder")
MAX_AGENTS = 4096
DEFAULT_DAYS = 365
LEASE_MS = 1000  # DESIGN §6: a frozen process is declared dead after about a second

# Messages an ACL rule may name in Zenoh 1.x (zenoh's AclMessage).
ACL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
                "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")


# ---- certificates ----------------------------------------------------------------------------
def agent_cn(turbine: int) -> str:
    """CN of turbine ``turbine``'s agent (zero-based, as in the key space)."""
    return f"agent-{turbine}"


def role_cns(n_agents: int, agent_hosts: AgentHosts | None = None) -> tuple[str, ...]:
    """Every role CN of a farm with ``n_agents`` agents (the router's CN excluded); with
    ``agent_hosts`` (host id → its turbines) the hosts' CNs too. Every turbine keeps its own
    ``agent-<i>`` certificate: an agent whose host died is restarted as a lone process."""
    _check_agents(n_agents)
    hosts = _check_hosts(agent_hosts or {}, n_agents)
    return (*FIXED_ROLE_CNS, *(agent_cn(i) for i in range(n_agents)),
            *(host_cn(h) for h in sorted(hosts)))


# host id → the turbines an agent host holds (wfdmpc.launch.plan decides the packing)
AgentHosts = dict[int, tuple[int, ...]]


def host_cn(host: int) -> str:
    """CN of agent host ``host`` (zero-based)."""
    return f"host-{host}"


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


def make_ca(directory: str | Path, name: str = CA_CN, days: int = DEFAULT_DAYS) -> Path:
    """Create a self-signed CA: ``ca.pem`` and ``ca-key.pem`` in ``directory``; returns ca.pem."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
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
    _write_private(out / "ca-key.pem", key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption()))
    (out / "ca.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return out / "ca.pem"


def issue_cert(directory: str | Path, cn: str, hosts: Sequence[str] = (),
               days: int = DEFAULT_DAYS) -> tuple[Path, Path]:
    """Sign ``<cn>.pem`` / ``<cn>-key.pem`` with the CA in ``directory``; returns (cert, key).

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
    ca_key = serialization.load_pem_private_key((out / "ca-key.pem").read_bytes(), None)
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
            .sign(ca_key, hashes.SHA256()))  # type: ignore[arg-type]
    cert_path, key_path = out / f"{cn}.pem", out / f"{cn}-key.pem"
    _write_private(key_path, key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption()))
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path, key_path


def gen_certs(directory: str | Path, farm: str, n_agents: int,
              hosts: Sequence[str] = (LOOPBACK,), days: int = DEFAULT_DAYS,
              extra_cns: Sequence[str] = (), agent_hosts: AgentHosts | None = None) -> Path:
    """A new CA, the router's certificate (SANs ``hosts``) and every role's, plus configs.

    Writes into ``directory``: ``ca.pem``, ``ca-key.pem``, ``<cn>.pem``/``<cn>-key.pem`` for
    ``router`` and every CN of :func:`role_cns` (and ``extra_cns``, e.g. a test's ``rogue``),
    ``acl.json`` (the router's ``access_control`` block for ``farm``) and
    ``<cn>.bus.json`` (a :meth:`BusSettings.from_dict` mapping for each role, connecting to
    ``tls/<hosts[0]>:7447``) and ``router.json5`` (the router's whole Zenoh config, listening
    there; also usable by ``zenohd -c``). Returns ``directory``.
    """
    FarmKeys(farm)
    if not hosts:
        raise ValueError("hosts: at least one address or name of the router is required")
    out = Path(directory)
    make_ca(out, days=days)
    issue_cert(out, ROUTER_CN, hosts, days)
    connect = f"tls/{_endpoint_host(hosts[0])}:7447"
    for cn in (*role_cns(n_agents, agent_hosts), *extra_cns):
        issue_cert(out, cn, (), days)
        settings = role_bus_dict(out, cn, (connect,))
        (out / f"{cn}.bus.json").write_text(json.dumps(settings, indent=2) + "\n")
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
def _host_keys(keys: FarmKeys, host: int, turbines: Sequence[int]) -> tuple[list[str], list[str]]:
    """An agent host's puts and tokens: exactly its own turbines' agent keys, plus its batch."""
    puts = [keys.host_iterates(host), keys.control(), keys.log("host", host),
            keys.result("host", host)]
    tokens = [keys.alive("host", host)]
    for i in turbines:
        puts += [keys.setpoint(i), keys.step_data(i), keys.admm_iterate(i),
                 keys.log("agent", i), keys.result("agent", i)]
        tokens.append(keys.alive("agent", i))
    return puts, tokens


def _put_keys(keys: FarmKeys, cn: str, n_agents: int,
              agent_hosts: AgentHosts | None = None) -> tuple[list[str], list[str]]:
    """(keys ``cn`` may put, liveliness tokens it may declare) — the table of the module doc."""
    p = keys.prefix
    if cn.startswith("host-"):
        h = int(cn.removeprefix("host-"))
        if h not in (agent_hosts or {}):
            raise ValueError(f"{cn}: no such agent host (allowed: "
                             f"{sorted(agent_hosts or {})})")
        return _host_keys(keys, h, (agent_hosts or {})[h])
    if cn.startswith("agent-"):
        i = int(cn.removeprefix("agent-"))
        if not 0 <= i < n_agents:
            raise ValueError(f"{cn}: turbine {i} is out of range (allowed: 0..{n_agents - 1})")
        own = [keys.setpoint(i), keys.step_data(i), keys.admm_iterate(i), keys.control(),
               keys.log("agent", i), keys.result("agent", i)]
        return own, [keys.alive("agent", i)]
    role_puts = {
        "plant": [keys.measurements(), keys.control()],
        "aggregator": [keys.admm_broadcast(), keys.verification(), keys.setpoints()],
        "reference": [keys.reference(), keys.control()],
        "launcher": [keys.control()],
        "recorder": [],
    }
    if cn not in role_puts:
        raise ValueError(f"CN {cn!r} is not a role (allowed: {', '.join(FIXED_ROLE_CNS)}, "
                         "agent-<i>)")
    return ([*role_puts[cn], f"{p}/log/{cn}/*", f"{p}/result/{cn}/*"],
            [keys.alive_all(cn)])


def build_acl(farm: str, n_agents: int,
              agent_hosts: AgentHosts | None = None) -> dict[str, Any]:
    """The router's ``access_control`` block: default deny, one subject and policy per CN.

    Rules: ``member-*`` lets every role declare (liveliness) subscribers and be delivered any
    put or token of the farm (egress); ``put-<cn>`` lets ``cn`` put its own keys and declare its
    own liveliness token (ingress). Zenoh matches subjects on the TLS peer's certificate CN.
    """
    keys = FarmKeys(farm)
    everything = [keys.everything()]
    rules: list[dict[str, Any]] = [
        {"id": "member-declare", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": ["declare_subscriber", "declare_liveliness_subscriber",
                      "liveliness_query"], "key_exprs": everything},
        {"id": "member-receive", "permission": "allow", "flows": ["egress"],
         "messages": ["put", "liveliness_token", "reply"], "key_exprs": everything},
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for cn in role_cns(n_agents, agent_hosts):
        puts, tokens = _put_keys(keys, cn, n_agents, agent_hosts)
        own = [f"put-{cn}"]
        rules.append({"id": f"put-{cn}", "permission": "allow", "flows": ["ingress"],
                      "messages": ["put"], "key_exprs": puts})
        rules.append({"id": f"token-{cn}", "permission": "allow", "flows": ["ingress"],
                      "messages": ["liveliness_token"], "key_exprs": tokens})
        own.append(f"token-{cn}")
        subjects.append({"id": f"cn-{cn}", "cert_common_names": [cn]})
        policies.append({"id": f"policy-{cn}", "subjects": [f"cn-{cn}"],
                         "rules": ["member-declare", "member-receive", *own]})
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
def run_router(settings: BusSettings) -> None:
    """Open a router session; print ``READY <zid> router listening on …``; serve until SIGTERM
    or SIGINT. The one router runner (``wfdmpc router`` and ``python -m wfdmpc.bus.security
    router`` both end here)."""
    import zenoh

    # Block the signals first so they wait for sigwait instead of killing the process mid-open.
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})
    session = zenoh.open(settings.to_zenoh())
    try:
        print(f"READY {session.info.zid()} router listening on {', '.join(settings.listen)}",
              flush=True)
        signal.sigwait({signal.SIGTERM, signal.SIGINT})
    finally:
        session.close()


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
    run = sub.add_parser("router", help="serve a TLS router with DIR/acl.json")
    run.add_argument("dir", help="directory written by gen-certs")
    run.add_argument("--listen", action="append", required=True, help="tls/<host>:<port>")
    run.add_argument("--no-acl", action="store_true", help="TLS only, no access control")
    acl = sub.add_parser("acl", help="print the router's access_control block as JSON")
    acl.add_argument("--farm", required=True)
    acl.add_argument("--agents", type=int, required=True)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "gen-certs":
            out = gen_certs(args.dir, args.farm, args.agents, tuple(args.host or (LOOPBACK,)),
                            args.days, tuple(args.extra_cn))
            print(f"wrote CA, router and {len(role_cns(args.agents))} role certificates, "
                  f"acl.json, router.json5 and <cn>.bus.json to {out}")
        elif args.command == "acl":
            print(json.dumps(build_acl(args.farm, args.agents), indent=2))
        else:
            acl_file = None if args.no_acl else Path(args.dir) / "acl.json"
            run_router(router_settings(args.dir, tuple(args.listen), acl_file))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
