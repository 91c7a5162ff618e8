"""``wfdmpc router``: a Zenoh router in a Python session, the hub of a deployment's clients.

Plain::

    wfdmpc router --listen tcp/127.0.0.1:7447 [--bus-config FILE] [--acl FILE]

Secure (mutual TLS, the per-CN ACL of :mod:`wfdmpc.bus.security`; DIR from ``gen-certs``)::

    wfdmpc router --listen tls/127.0.0.1:7447 --secure DIR [--acl FILE | --no-acl]
                  [--deny-log FILE]

``--deny-log FILE`` keeps every ACL denial (per CN, message, flow and key, with counts) in FILE
and prints the first of each to stderr (:mod:`wfdmpc.bus.acl_log`).

The router prints ``READY <zid> router listening on …`` once its session is open (deployment
runners wait for ``READY``) and serves until SIGTERM/SIGINT.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wfdmpc.bus import security
from wfdmpc.bus.zconfig import BusSettings


def router_bus_settings(listen: list[str], bus_config: Path | None = None,
                        secure_dir: Path | None = None, acl_file: Path | None = None,
                        no_acl: bool = False) -> BusSettings:
    """The router's settings from the command-line options (see the module doc).

    With ``secure_dir`` the router is TLS-only with mutual TLS and the ACL ``acl_file``
    (default ``secure_dir/acl.json``; ``no_acl``: none). Without it, ``bus_config`` (a JSON
    file of BusSettings fields) and ``acl_file`` apply to a plain router.
    """
    if secure_dir is not None:
        if bus_config is not None:
            raise ValueError("router: --secure DIR and --bus-config FILE exclude each other "
                             "(the secure router's settings all come from DIR)")
        if no_acl and acl_file is not None:
            raise ValueError("router: --acl FILE and --no-acl exclude each other")
        if not listen:
            raise ValueError("router: give at least one --listen tls/<host>:<port>")
        acl = None if no_acl else Path(acl_file or Path(secure_dir) / "acl.json")
        if acl is not None and not acl.is_file():
            raise ValueError(f"router: --acl {acl} does not exist (run gen-certs first)")
        return security.router_settings(secure_dir, tuple(listen), acl)
    if no_acl:
        raise ValueError("router: --no-acl only goes with --secure DIR")
    data = json.loads(Path(bus_config).read_text()) if bus_config else {}
    data["mode"] = "router"
    data["listen"] = list(listen) or data.get("listen", [])
    if not data["listen"]:
        raise ValueError("router: give at least one --listen ENDPOINT, e.g. tcp/127.0.0.1:7447")
    if acl_file is not None:
        data["access_control_file"] = str(acl_file)
    return BusSettings.from_dict(data)


def run_router(listen: list[str], bus_config: Path | None, secure_dir: Path | None = None,
               acl_file: Path | None = None, no_acl: bool = False,
               deny_log: Path | None = None) -> int:
    try:
        settings = router_bus_settings(listen, bus_config, secure_dir, acl_file, no_acl)
        if deny_log is not None and settings.access_control_file is None:
            raise ValueError("router: --deny-log needs an ACL (--secure DIR or --acl FILE)")
    except ValueError as err:
        raise SystemExit(str(err)) from None
    security.run_router(settings, deny_log)  # the one router runner
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("router", help="run a Zenoh router (the hub a deployment connects to)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--bus-config", type=Path, help="JSON file of BusSettings fields (TLS, ...)")
    p.add_argument("--secure", type=Path, metavar="DIR",
                   help="mutual-TLS router with the certificates and acl.json of DIR "
                        "(written by 'python -m wfdmpc.bus.security gen-certs')")
    p.add_argument("--acl", type=Path, metavar="FILE",
                   help="access_control block (JSON) to enforce (default with --secure: "
                        "DIR/acl.json)")
    p.add_argument("--no-acl", action="store_true", help="with --secure: TLS only, no ACL")
    p.add_argument("--deny-log", type=Path, metavar="FILE",
                   help="keep every ACL denial in FILE (JSON lines: cn, action, flow, key, count)")
    p.set_defaults(func=lambda args: run_router(args.listen, args.bus_config, args.secure,
                                                args.acl, args.no_acl, args.deny_log))
