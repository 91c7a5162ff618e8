"""The ``wfdmpc`` command: a thin dispatcher over one module per subcommand.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Handlers parse, build a config, and call library code; no logic lives here.
The CLI is the top layer (see :mod:`wfdmpc.layers`): it imports the bus processes directly.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from types import ModuleType

from agents import agent_host, aggregator, reference_role
from wfdmpc import __version__
from wfdmpc.cli import (
    bench,
    compare,
    launch,
    monitor,
    mpc,
    plant,
    report,
    run,
    scenarios,
    soak,
    sweep,
)
from wfdmpc.config.base import UsageError
from wfdmpc.io.lifeline import follow_parent_from_env
from wfdmpc.launch import router

DEBUG_ENV = "WFDMPC_DEBUG"  # "1": every error shows its traceback (as --debug); set for roles

# subcommand -> module; one line per subcommand, in the order shown by --help.
COMMANDS: dict[str, ModuleType] = {
    "scenarios": scenarios,
    "mpc": mpc,
    "run": run,
    "compare": compare,
    "launch": launch,
    "monitor": monitor,
    "agent": agent_host,
    "aggregator": aggregator,
    "reference": reference_role,
    "router": router,
    "plant": plant,
    "bench": bench,
    "sweep": sweep,
    "soak": soak,
    "report": report,
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wfdmpc", description="Distributed MPC of wind farms: power tracking with minimal "
        "fatigue loads, on a WFSim-class 2-D dynamic wake model.")
    parser.add_argument("--version", action="version", version=f"wfdmpc {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help=f"show the traceback of any error (also: {DEBUG_ENV}=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS.values():
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand. The one place errors become exit codes, for every subcommand:

    0 success; 1 the run finished but not complete (or a solve was not usable); 2 bad input
    (:class:`UsageError`: a file, field, option or endpoint, named in one line); 130 Ctrl-C.
    An unexpected error (a bug) exits 1 with one line; ``--debug`` shows its traceback.
    """
    follow_parent_from_env()  # a role of a deployment dies with its launcher (no orphans)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    debug = bool(args.debug) or os.environ.get(DEBUG_ENV, "") not in ("", "0")
    try:
        return int(args.func(args) or 0)
    except UsageError as err:
        return _report(err, debug, code=2)
    except OSError as err:  # a path the user gave: missing, not writable, a directory, ...
        where = f"{err.filename}: " if err.filename else ""
        return _report(err, debug, code=2, text=f"{where}{err.strerror or err}")
    except KeyboardInterrupt:
        print("wfdmpc: interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        return _report(err, debug, code=1, text=f"internal error ({type(err).__name__}): {err} "
                       "(rerun with --debug for the traceback)")


def _report(err: BaseException, debug: bool, *, code: int, text: str | None = None) -> int:
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    print(f"wfdmpc: {text if text is not None else err}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
