"""``wfdmpc router``: a Zenoh router in a Python session, the hub of a deployment's clients."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.launch.role import StopFlag


def run_router(listen: list[str], bus_config: Path | None) -> int:
    import zenoh

    data = json.loads(Path(bus_config).read_text()) if bus_config else {}
    data["mode"] = "router"
    data["listen"] = list(listen) or data.get("listen", [])
    if not data["listen"]:
        raise SystemExit("router: give at least one --listen ENDPOINT, e.g. tcp/127.0.0.1:7447")
    settings = BusSettings.from_dict(data)
    stop = StopFlag()
    session = zenoh.open(settings.to_zenoh())
    try:
        print(f"router listening on {', '.join(settings.listen)}", flush=True)
        while not stop:
            stop.wait(0.5)
    finally:
        session.close()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("router", help="run a Zenoh router (the hub a deployment connects to)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--bus-config", type=Path, help="JSON file of BusSettings fields (TLS, ...)")
    p.set_defaults(func=lambda args: run_router(args.listen, args.bus_config))
