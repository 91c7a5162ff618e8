"""The ``wfdmpc`` command: a thin dispatcher over one module per subcommand.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Handlers parse, build a config, and call library code; no logic lives here.
The CLI is the top layer (see :mod:`wfdmpc.layers`): it imports the bus processes directly.
"""

from __future__ import annotations

import argparse
import sys
from types import ModuleType

from agents import agent_host, aggregator, reference_role
from wfdmpc import __version__
from wfdmpc.cli import bench, compare, launch, mpc, plant, report, run, scenarios, sweep
from wfdmpc.config import ScenarioError
from wfdmpc.io.lifeline import follow_parent_from_env
from wfdmpc.launch import router

# subcommand -> module; one line per subcommand, in the order shown by --help.
COMMANDS: dict[str, ModuleType] = {
    "scenarios": scenarios,
    "mpc": mpc,
    "run": run,
    "compare": compare,
    "launch": launch,
    "agent": agent_host,
    "aggregator": aggregator,
    "reference": reference_role,
    "router": router,
    "plant": plant,
    "bench": bench,
    "sweep": sweep,
    "report": report,
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wfdmpc", description="Distributed MPC of wind farms: power tracking with minimal "
        "fatigue loads, on a WFSim-class 2-D dynamic wake model.")
    parser.add_argument("--version", action="version", version=f"wfdmpc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS.values():
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    follow_parent_from_env()  # a role of a deployment dies with its launcher (no orphans)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ScenarioError as err:
        print(f"wfdmpc: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wfdmpc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
