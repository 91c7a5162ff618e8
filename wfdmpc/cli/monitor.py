"""``wfdmpc monitor``: the live web page of a deployment, or the replay of a run directory.

    wfdmpc monitor RUN_DIR [--port P] [--speed STEPS_PER_S]        # replay a finished run
    wfdmpc monitor --connect tcp/HOST:7447 --farm NAME --scenario FILE --port P   # attach

It listens on 127.0.0.1 only, unless ``--bind ADDRESS`` says otherwise (with a warning: the page
has no authentication).
"""

from __future__ import annotations

import argparse
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from wfdmpc.config import ScenarioError
from wfdmpc.launch.role import StopFlag, add_role_arguments, role_context
from wfdmpc.monitor.server import EXPOSED_WARNING, MonitorServer, is_loopback

if TYPE_CHECKING:
    from wfdmpc.launch import MonitorPlan

# The dispatcher imports every command module in every role process: the monitor's own
# modules (scipy through the frequency block, netCDF4, the launcher) load only when used.

DEFAULT_PORT = 5006


def add_server_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"HTTP port of the page (default: {DEFAULT_PORT})")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                   help="address to listen on (default: 127.0.0.1); any other address lets "
                        "anyone who can reach the port read the farm's data")


def add_monitor_arguments(p: argparse.ArgumentParser) -> None:
    """``--monitor PORT`` (and ``--monitor-bind``) of the commands that start a deployment."""
    p.add_argument("--monitor", type=int, metavar="PORT",
                   help="start the web monitor with the deployment on http://127.0.0.1:PORT/")
    p.add_argument("--monitor-bind", default="127.0.0.1", metavar="ADDRESS",
                   help="address the monitor listens on (default: 127.0.0.1; any other lets "
                        "anyone who can reach the port read the farm's data)")


def monitor_plan(args: argparse.Namespace) -> MonitorPlan | None:
    """The MonitorPlan of ``--monitor`` (None without it); a bad port is refused by name."""
    from wfdmpc.launch import MonitorPlan

    if args.monitor is None:
        return None
    if not 0 < args.monitor < 65536:
        raise ScenarioError(f"--monitor {args.monitor} is out of range (allowed: 1..65535)")
    if not is_loopback(args.monitor_bind):
        print(EXPOSED_WARNING.format(address=args.monitor_bind, port=args.monitor))
    return MonitorPlan(args.monitor, args.monitor_bind)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("monitor", help="live web monitor of a deployment, or replay RUN_DIR")
    p.add_argument("replay_dir", nargs="?", type=Path, metavar="RUN_DIR",
                   help="replay this run directory (timeseries.nc, verification.jsonl) "
                        "instead of attaching to the bus")
    p.add_argument("--speed", type=float, default=0.0, metavar="STEPS_PER_S",
                   help="replay pace in steps per second (default 0: the whole run at once)")
    add_server_arguments(p)
    add_role_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 < args.port < 65536:
        raise ScenarioError(f"--port {args.port} is out of range (allowed: 1..65535)")
    if args.speed < 0:
        raise ScenarioError(f"--speed {args.speed} is out of range (allowed: ≥ 0 steps/s)")
    if args.replay_dir is None:
        from agents.monitor_role import run_monitor

        return run_monitor(role_context(args), args.port, args.bind)
    return replay_run_dir(args.replay_dir, args.port, args.bind, args.speed)


def replay_run_dir(run_dir: Path, port: int, address: str, speed: float) -> int:
    """Serve the replay of ``run_dir`` until Ctrl-C."""
    from wfdmpc.monitor.replay import RunFiles, layout_of, replay
    from wfdmpc.monitor.state import MonitorState

    files = RunFiles(run_dir)
    state = MonitorState(layout_of(files.scenario))
    server = MonitorServer(state, port, address, mode=f"replay of {run_dir}")
    if not is_loopback(address):
        print(EXPOSED_WARNING.format(address=address, port=port), flush=True)
    stop = StopFlag()
    server.start()
    print(f"monitor: replay of {run_dir} ({files.steps} steps, {state.layout.n} turbines); "
          f"serving {server.url}", flush=True)
    halt = threading.Event()
    feeder = threading.Thread(target=replay, args=(files, state, speed or None, halt),
                              daemon=True)
    feeder.start()
    try:
        while not stop.wait(0.5):
            pass
    finally:
        halt.set()
        feeder.join(timeout=5.0)
        server.stop()
    return 0
