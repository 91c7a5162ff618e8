"""What every bus role shares: its command-line options, its context, its exit report.

A role is started by the launcher or by hand on another host; either way it gets the same
scenario file, the bus endpoints and the farm name, so one config describes the deployment.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import threading
from dataclasses import dataclass
from pathlib import Path

from wfdmpc.bus.codec import Limits
from wfdmpc.bus.endpoint import BusCounters, Endpoint, Liveness
from wfdmpc.bus.impairment import Impairment
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import DEFAULT_SCENARIO, Scenario, load_scenario
from wfdmpc.config.base import UsageError
from wfdmpc.config.files import read_user_text
from wfdmpc.io.summary import write_json_atomic

DEFAULT_FARM = "farm"
LAUNCHER_ID = "0"


@dataclass(frozen=True)
class RoleContext:
    scenario: Scenario
    keys: FarmKeys
    limits: Limits
    bus: BusSettings
    run_dir: Path | None
    follow_launcher: bool

    @property
    def n_turbines(self) -> int:
        return self.scenario.plant.turbines.count

    def endpoint(self, role: str, ident: str | int):
        """This role's bus endpoint: the scenario's link impairment (tests), and the liveliness
        token held back until the role calls ``announce()`` after subscribing."""
        return Endpoint(self.bus, self.keys, role, ident, self.limits, announce=False,
                        impairment=Impairment.from_config(self.scenario.distributed))


def add_role_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help=f"scenario name or TOML file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to, e.g. tcp/10.0.0.1:7447 (repeatable)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on (default: loopback, any port)")
    p.add_argument("--bus-mode", choices=["client", "peer"], default="client",
                   help="Zenoh mode: client (through a router, the default) or peer")
    p.add_argument("--bus-config", type=Path,
                   help="JSON5/TOML-free JSON file of BusSettings fields (TLS, auth, ...)")
    p.add_argument("--farm", default=DEFAULT_FARM, help="key prefix of this farm on the bus")
    p.add_argument("--run-dir", type=Path, help="where this role writes its results and report")
    p.add_argument("--follow-launcher", action="store_true",
                   help="exit when the launcher's liveliness token disappears")


def bus_settings(args: argparse.Namespace) -> BusSettings:
    import json

    data: dict = {}
    if args.bus_config is not None:
        try:
            data = json.loads(read_user_text(args.bus_config, "bus config (JSON)"))
        except json.JSONDecodeError as err:
            raise UsageError(f"--bus-config {args.bus_config}: not valid JSON: {err}") from None
        if not isinstance(data, dict):
            raise UsageError(f"--bus-config {args.bus_config}: must hold a JSON object")
    data.setdefault("mode", args.bus_mode)
    if args.connect:
        data["connect"] = list(args.connect)
    if args.listen:
        data["listen"] = list(args.listen)
    if data.get("mode") == "client" and not data.get("connect"):
        raise UsageError("--connect: a role in client mode needs the endpoint of a Zenoh router, "
                         "e.g. --connect tcp/127.0.0.1:7447 (start one with 'wfdmpc router "
                         "--listen tcp/0.0.0.0:7447'), or use --bus-mode peer")
    try:
        return BusSettings.from_dict(data)
    except (ValueError, TypeError) as err:
        raise UsageError(f"bus settings refused: {err}") from None


def agent_role_name(turbine: int, restart: int = 0) -> str:
    """The name people read for the agent of 0-based ``turbine``: ``agent-1`` is WT1's
    (logs, role reports, process names), ``agent-1-r2`` its second restart."""
    return f"agent-{turbine + 1}" if restart == 0 else f"agent-{turbine + 1}-r{restart}"


def turbine_index(number: int, n_turbines: int, flag: str = "--turbine") -> int:
    """The 0-based index of turbine ``number`` as a person types it (WT1 = 1)."""
    if not 1 <= number <= n_turbines:
        raise UsageError(f"{flag} {number}: no such turbine (allowed: 1..{n_turbines}, WT1 = 1)")
    return number - 1


def role_context(args: argparse.Namespace) -> RoleContext:
    scenario = load_scenario(args.scenario)
    return RoleContext(
        scenario=scenario, keys=FarmKeys(args.farm),
        limits=Limits(scenario.plant.turbines.count, scenario.control.horizon),
        bus=bus_settings(args), run_dir=args.run_dir, follow_launcher=args.follow_launcher)


def is_launcher_gone(event: object, ctx: RoleContext) -> bool:
    """True for the DELETE of the launcher's token when this role follows the launcher."""
    return (ctx.follow_launcher and isinstance(event, Liveness) and not event.alive
            and event.role == "launcher" and event.ident == LAUNCHER_ID)


class StopFlag:
    """Set by SIGTERM/SIGINT so a role's loop ends cleanly and closes its session."""

    def __init__(self) -> None:
        self._event = threading.Event()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._set)

    def _set(self, *_: object) -> None:
        self._event.set()

    def __bool__(self) -> bool:
        return self._event.is_set()

    def set(self) -> None:
        self._event.set()

    def wait(self, timeout_s: float) -> bool:
        return self._event.wait(timeout_s)


def peak_rss_MB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def pss_MB() -> float | None:
    """Proportional set size: this process's memory with shared pages split among their users
    (the honest per-process share when 64 agents map the same libraries). None off Linux."""
    try:
        for line in Path("/proc/self/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def write_role_report(ctx: RoleContext, name: str, counters: BusCounters, **extra: object) -> None:
    """``run_dir/roles/<name>.json``: pid, peak memory, bus counters and role-specific numbers."""
    if ctx.run_dir is None:
        return
    out = Path(ctx.run_dir) / "roles"
    out.mkdir(parents=True, exist_ok=True)
    path, restart = out / f"{name}.json", 0
    while path.exists():  # a restarted role keeps its predecessor's report
        restart += 1
        path = out / f"{name}-r{restart}.json"
    write_json_atomic(path, {
        "name": name, "pid": os.getpid(), "peak_rss_MB": peak_rss_MB(), "pss_MB": pss_MB(),
        "messages_sent": sum(counters.sent.values()),
        "messages_received": sum(counters.received.values()),
        "bad_messages_dropped": counters.n_bad,
        "bad_by_reason": {f"{k}|{c}": n for (k, c), n in counters.bad.items()},
        "impairment_dropped": counters.impairment_dropped,
        "impairment_resent": counters.impairment_resent,
        "bus_links_peak": {"routers": counters.router_links_peak,
                           "peers": counters.peer_links_peak},
        **extra})
