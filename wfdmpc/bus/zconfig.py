"""Zenoh session configuration of a wfdmpc process, from one small frozen :class:`BusSettings`.

Defaults follow docs/design.md §6: peer mode (no router needed), multicast scouting off, explicit
loopback endpoints, lease 1000 ms (a frozen process is declared dead after about a second; a
killed one is seen at once because its TCP link closes). A typical single-host deployment has
one *hub* that listens on a known port and *spokes* that connect to it
(:meth:`BusSettings.hub`, :meth:`BusSettings.spoke`); gossip scouting then meshes the peers.

TLS and user/password authentication are Zenoh's own (``transport/link/tls/*``,
``transport/auth/usrpwd/*``); the paths given here are passed through unchanged, after checking
that the files exist. A router may also get an access-control list (``access_control``, read
from a JSON/JSON5 file) and a protocol whitelist (``transport/link/protocols``); the secure
deployment built from these is in :mod:`wfdmpc.bus.security`.

A client listens nowhere unless ``listen`` says so: it accepts no sessions, and an idle
listener is one more door to audit.
"""

from __future__ import annotations

import difflib
import json
import re
import socket
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

# zenoh is imported lazily: importing it before a fork is unsafe (docs/design.md §6)
if TYPE_CHECKING:
    import zenoh

Mode = Literal["peer", "client", "router"]
MODES: tuple[str, ...] = ("peer", "client", "router")
PROTOCOLS: tuple[str, ...] = ("tcp", "udp", "tls", "quic")
LOOPBACK = "127.0.0.1"

# Zenoh's async runtimes (ZENOH_RUNTIME, RON syntax): one worker thread each. A deployment runs
# 60+ sessions on a 2-core machine; Zenoh's default thread pools then mostly contend for the
# cores. Measured with 64 agents (bench admm, 15 s): 38 ms → 20 ms per ADMM iteration.
LEAN_ZENOH_RUNTIME = ("(app: (worker_threads: 1), acc: (worker_threads: 1), "
                      "net: (worker_threads: 1), tx: (worker_threads: 1), "
                      "rx: (worker_threads: 1))")

_HOST = r"(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?)"
_ENDPOINT = re.compile(rf"(?P<proto>[a-z]+)/(?P<host>{_HOST}):(?P<port>[0-9]{{1,5}})")


def check_endpoint(endpoint: str, what: str, *, allow_port_zero: bool) -> str:
    """Return ``endpoint`` if it has the form ``tcp/127.0.0.1:7447``, else raise ValueError.

    ``proto`` is one of :data:`PROTOCOLS`; the host is an IPv4 address, a host name or a
    bracketed IPv6 address; the port is 1..65535 (0 = "any free port" only when listening).
    """
    m = _ENDPOINT.fullmatch(endpoint) if isinstance(endpoint, str) else None
    form = "'<proto>/<host>:<port>', e.g. 'tcp/127.0.0.1:7447'"
    if m is None:
        raise ValueError(f"{what}: {endpoint!r} is not an endpoint of the form {form}")
    if m["proto"] not in PROTOCOLS:
        raise ValueError(f"{what}: {endpoint!r} has protocol {m['proto']!r} "
                         f"(allowed: {', '.join(PROTOCOLS)})")
    port = int(m["port"])
    low = 0 if allow_port_zero else 1
    if not low <= port <= 65535:
        raise ValueError(f"{what}: {endpoint!r} has port {port} (allowed: {low}..65535)")
    return endpoint


def _check_file(path: str | None, what: str) -> None:
    if path is not None and not Path(path).is_file():
        raise ValueError(f"{what}: file {path!r} does not exist")


@dataclass(frozen=True)
class BusSettings:
    """How one process joins the bus. All fields are plain values so it pickles (spawn)."""

    mode: Mode = "peer"
    # Endpoints this process listens on; empty means "loopback, any free port" (never all
    # interfaces: Zenoh's own default is tcp/[::]:0).
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    gossip_scouting: bool = True
    lease_ms: int = 1000
    # Link protocols this session may use at all (Zenoh's whitelist); empty: all of PROTOCOLS.
    link_protocols: tuple[str, ...] = ()
    # Optional TLS (paths to PEM files) and user/password authentication, passed to Zenoh.
    tls_root_ca_certificate: str | None = None
    tls_listen_certificate: str | None = None
    tls_listen_private_key: str | None = None
    tls_connect_certificate: str | None = None
    tls_connect_private_key: str | None = None
    tls_enable_mtls: bool = False
    auth_user: str | None = None
    auth_password_file: str | None = None  # the password is read at session open, never stored
    auth_dictionary_file: str | None = None  # "user:password" lines, checked by the accepter
    # Close a TLS link when the peer's certificate expires (else only new links are refused).
    tls_close_link_on_expiration: bool = False
    # JSON/JSON5 file holding Zenoh's whole ``access_control`` block (routers); read at open.
    access_control_file: str | None = None
    # Any other Zenoh setting as (key, JSON5 value) pairs, e.g. ("transport/link/tx/batch_size",
    # "8192"); applied last.
    extra: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"bus.mode = {self.mode!r} is unknown (allowed: {', '.join(MODES)})")
        for name in ("listen", "connect", "link_protocols", "extra"):
            if not isinstance(getattr(self, name), tuple):
                raise ValueError(f"bus.{name} must be a tuple; got {getattr(self, name)!r}")
        for i, ep in enumerate(self.listen):
            check_endpoint(ep, f"bus.listen[{i}]", allow_port_zero=True)
        for i, ep in enumerate(self.connect):
            check_endpoint(ep, f"bus.connect[{i}]", allow_port_zero=False)
        for i, proto in enumerate(self.link_protocols):
            if proto not in PROTOCOLS:
                raise ValueError(f"bus.link_protocols[{i}] = {proto!r} is unknown "
                                 f"(allowed: {', '.join(PROTOCOLS)})")
        if self.link_protocols:
            for name in ("listen", "connect"):
                for i, ep in enumerate(getattr(self, name)):
                    if ep.split("/", 1)[0] not in self.link_protocols:
                        raise ValueError(f"bus.{name}[{i}]: {ep!r} uses a protocol outside "
                                         f"bus.link_protocols {list(self.link_protocols)}")
        if self.mode == "client" and not self.connect:
            raise ValueError("bus.connect: client mode needs at least one endpoint to connect to")
        if (isinstance(self.lease_ms, bool) or not isinstance(self.lease_ms, int)
                or not 100 <= self.lease_ms <= 600_000):
            raise ValueError(f"bus.lease_ms = {self.lease_ms!r} is out of range "
                             "(allowed: an integer in 100..600000 ms)")
        for name in ("tls_root_ca_certificate", "tls_listen_certificate", "tls_listen_private_key",
                     "tls_connect_certificate", "tls_connect_private_key", "auth_password_file",
                     "auth_dictionary_file", "access_control_file"):
            _check_file(getattr(self, name), f"bus.{name}")
        if (self.auth_user is None) != (self.auth_password_file is None):
            raise ValueError("bus.auth_user and bus.auth_password_file go together "
                             "(set both or neither)")
        for i, item in enumerate(self.extra):
            if (not isinstance(item, tuple) or len(item) != 2
                    or not all(isinstance(x, str) for x in item)):
                raise ValueError(f"bus.extra[{i}] must be a (key, json5 value) pair of strings")

    # ---- common layouts ------------------------------------------------------------------
    @classmethod
    def hub(cls, port: int, host: str = LOOPBACK, **kw: Any) -> BusSettings:
        """A peer that listens on ``tcp/<host>:<port>`` for the others to connect to."""
        return cls(listen=(f"tcp/{host}:{port}",), **kw)

    @classmethod
    def spoke(cls, port: int, host: str = LOOPBACK, **kw: Any) -> BusSettings:
        """A peer that connects to the hub at ``tcp/<host>:<port>`` (listening on loopback)."""
        return cls(connect=(f"tcp/{host}:{port}",), **kw)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BusSettings:
        """Build from a TOML/JSON mapping; unknown keys are refused with the closest name."""
        valid = [f.name for f in fields(cls)]
        for key in data:
            if key not in valid:
                close = difflib.get_close_matches(key, valid, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ValueError(f"bus.{key}: unknown key{hint}; valid keys: {', '.join(valid)}")
        conv = dict(data)
        for name in ("listen", "connect", "link_protocols"):
            if name in conv and isinstance(conv[name], list):
                conv[name] = tuple(conv[name])
        if "extra" in conv and isinstance(conv["extra"], dict):
            conv["extra"] = tuple((str(k), str(v)) for k, v in conv["extra"].items())
        return cls(**conv)

    # ---- to Zenoh ------------------------------------------------------------------------
    def json5_items(self) -> list[tuple[str, str]]:
        """The (key, JSON5 value) pairs given to ``zenoh.Config.insert_json5``, in order."""
        listen = list(self.listen)
        if not listen and self.mode != "client":
            listen = [f"tcp/{LOOPBACK}:0"]
        items = [
            ("mode", json.dumps(self.mode)),
            ("listen/endpoints", json.dumps(listen)),
            ("connect/endpoints", json.dumps(list(self.connect))),
            ("scouting/multicast/enabled", json.dumps(self.multicast_scouting)),
            ("scouting/gossip/enabled", json.dumps(self.gossip_scouting)),
            ("transport/link/tx/lease", json.dumps(self.lease_ms)),
        ]
        tls = {
            "root_ca_certificate": self.tls_root_ca_certificate,
            "listen_certificate": self.tls_listen_certificate,
            "listen_private_key": self.tls_listen_private_key,
            "connect_certificate": self.tls_connect_certificate,
            "connect_private_key": self.tls_connect_private_key,
        }
        items += [(f"transport/link/tls/{k}", json.dumps(v)) for k, v in tls.items()
                  if v is not None]
        if self.link_protocols:
            items.append(("transport/link/protocols", json.dumps(list(self.link_protocols))))
        if self.tls_enable_mtls:
            items.append(("transport/link/tls/enable_mtls", "true"))
        if self.tls_close_link_on_expiration:
            items.append(("transport/link/tls/close_link_on_expiration", "true"))
        if self.auth_dictionary_file is not None:
            items.append(("transport/auth/usrpwd/dictionary_file",
                          json.dumps(self.auth_dictionary_file)))
        if self.auth_user is not None and self.auth_password_file is not None:
            password = Path(self.auth_password_file).read_text().strip()
            items.append(("transport/auth/usrpwd/user", json.dumps(self.auth_user)))
            items.append(("transport/auth/usrpwd/password", json.dumps(password)))
        if self.access_control_file is not None:
            items.append(("access_control", Path(self.access_control_file).read_text()))
        items += list(self.extra)
        return items

    def zenoh_dict(self) -> dict[str, Any]:
        """The same settings as one nested Zenoh config mapping (e.g. to write a JSON5 file).

        Values are read back from Zenoh, which parsed the JSON5 (``extra``, the ACL file), so
        the mapping holds what Zenoh will use. The password is included in clear if set.
        """
        config = self.to_zenoh()
        out: dict[str, Any] = {}
        for key, _ in self.json5_items():
            *parents, leaf = key.split("/")
            node = out
            for part in parents:
                node = node.setdefault(part, {})
            node[leaf] = json.loads(config.get_json(key))
        return out

    def to_zenoh(self) -> zenoh.Config:
        """A ``zenoh.Config`` for these settings; a key Zenoh refuses raises ValueError."""
        import zenoh

        config = zenoh.Config()
        for key, value in self.json5_items():
            try:
                config.insert_json5(key, value)
            except Exception as err:  # zenoh raises its own ZError; name the key instead
                shown = "***" if key.endswith("password") else value
                raise ValueError(f"zenoh refused config {key} = {shown}: {err}") from None
        return config


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now (the OS picks it).

    There is a small race: another process may take it before Zenoh binds. Fine for tests and
    for a launcher that starts its hub right away.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((LOOPBACK, 0))
        return int(sock.getsockname()[1])
