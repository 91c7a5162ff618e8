"""The ``wfdmpc`` command: a thin dispatcher over one module per subcommand.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Handlers parse, build a config, and call library code; no logic lives here.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from wfdmpc import __version__
from wfdmpc.config import ScenarioError
from wfdmpc.launch.lifeline import follow_parent_from_env

# subcommand -> module; one line per subcommand, in the order shown by --help.
COMMANDS: dict[str, str] = {
    "scenarios": "wfdmpc.cli.scenarios",
    "mpc": "wfdmpc.cli.mpc",
    "run": "wfdmpc.cli.run",
    "compare": "wfdmpc.cli.compare",
    "launch": "wfdmpc.cli.launch",
    "agent": "agents.agent_host",
    "aggregator": "agents.aggregator",
    "reference": "agents.reference_role",
    "router": "wfdmpc.launch.router",
    "plant": "wfdmpc.cli.plant",
    "bench": "wfdmpc.cli.bench",
    "sweep": "wfdmpc.cli.sweep",
    "report": "wfdmpc.cli.report",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wfdmpc", description="Distributed MPC of wind farms: power tracking with minimal "
        "fatigue loads, on a WFSim-class 2-D dynamic wake model.")
    parser.add_argument("--version", action="version", version=f"wfdmpc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(module).register(sub)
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
