"""The ``wfdmpc`` command: a thin dispatcher over one module per subcommand.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Handlers parse, build a config, and call library code; no logic lives here.
The CLI is the top layer (see :mod:`wfdmpc.layers`): it imports the bus processes directly.

Only the module of the subcommand being run is imported: every role of a deployment is a
``python -m wfdmpc <role>`` process, and importing every subcommand (the closed loop, the plant,
the solvers, the estimator) cost each of them about 1.2 s of CPU on a 2-core machine where five
start at once. ``--help``, no command or an unknown one import them all, to list them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

from wfdmpc import __version__
from wfdmpc.config.base import UsageError
from wfdmpc.io.lifeline import follow_parent_from_env

DEBUG_ENV = "WFDMPC_DEBUG"  # "1": every error shows its traceback (as --debug); set for roles

# subcommand -> the module that registers it (imported when it runs, or to list it); one line
# per subcommand, in the order shown by --help.
COMMANDS: dict[str, str] = {
    "scenarios": "wfdmpc.cli.scenarios",
    "mpc": "wfdmpc.cli.mpc",
    "run": "wfdmpc.cli.run",
    "compare": "wfdmpc.cli.compare",
    "launch": "wfdmpc.cli.launch",
    "monitor": "wfdmpc.cli.monitor",
    "agent": "agents.agent_host",
    "aggregator": "agents.aggregator",
    "reference": "agents.reference_role",
    "router": "wfdmpc.launch.router",
    "plant": "wfdmpc.cli.plant",
    "bench": "wfdmpc.cli.bench",
    "sweep": "wfdmpc.cli.sweep",
    "soak": "wfdmpc.cli.soak",
    "report": "wfdmpc.cli.report",
}

# Subcommands whose process leaves the moment its work is done, without the interpreter's
# teardown: the roles of a deployment (they close their bus session, files and helper processes
# themselves), whose exits the launcher waits for. Tearing down their modules and heaps took each
# 0.1-0.5 s of CPU, all at once on 2 cores (the deployment's shutdown: 0.6-0.9 s, 0.3-0.4 s
# without). Not the aggregator: its verifier's multiprocessing queues unregister at teardown.
QUICK_EXIT = frozenset({"agent", "plant", "reference", "router"})

# the options of the top-level parser that may stand before the subcommand without changing
# what the subcommand's parser alone does (argparse also takes unique prefixes, "--deb")
_PASS_THROUGH = ("--debug",)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or of ``command`` alone (a key of :data:`COMMANDS`)."""
    parser = argparse.ArgumentParser(
        prog="wfdmpc", description="Distributed MPC of wind farms: power tracking with minimal "
        "fatigue loads, on a WFSim-class 2-D dynamic wake model.")
    parser.add_argument("--version", action="version", version=f"wfdmpc {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help=f"show the traceback of any error (also: {DEBUG_ENV}=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        if command is None or name == command:
            importlib.import_module(module).register(sub)
    return parser


def command_of(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` runs, when its parser alone parses ``argv`` as the full one does.

    None (the full parser is needed) for no command, an unknown one, or any top-level option
    before it other than ``--debug`` (``-h`` and ``--version`` act before the subcommand; an
    unknown option is an error that lists nothing).
    """
    for arg in argv:
        if arg.startswith("-"):
            if len(arg) > 2 and any(o.startswith(arg) for o in _PASS_THROUGH):
                continue
            return None
        return arg if arg in COMMANDS else None
    return None


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand. The one place errors become exit codes, for every subcommand:

    0 success; 1 the run finished but not complete (or a solve was not usable); 2 bad input
    (:class:`UsageError`: a file, field, option or endpoint, named in one line); 130 Ctrl-C.
    An unexpected error (a bug) exits 1 with one line; ``--debug`` shows its traceback.
    """
    follow_parent_from_env()  # a role of a deployment dies with its launcher (no orphans)
    parser = build_parser(command_of(sys.argv[1:] if argv is None else argv))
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


def quick_exit(code: int) -> NoReturn:
    """Flush stdout and stderr and end the process now, skipping the interpreter's teardown
    (atexit handlers, module finalisation); see :data:`QUICK_EXIT`."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing left to say there
            pass
    os._exit(code)


def _report(err: BaseException, debug: bool, *, code: int, text: str | None = None) -> int:
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    print(f"wfdmpc: {text if text is not None else err}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
