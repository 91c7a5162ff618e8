"""``wfdmpc scenarios [list | show NAME | import FILE [--base NAME] [-o OUT.toml]]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from wfdmpc.config import BUILTIN_SCENARIOS, DEFAULT_SCENARIO, load_scenario, scenario_to_toml
from wfdmpc.layout import import_layout


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios", help="list built-in scenarios; 'show NAME' prints one as TOML; "
        "'import FILE' turns a FLORIS v4 or windIO layout into a scenario")
    p.add_argument("action", nargs="?", choices=["list", "show", "import"], default="list")
    p.add_argument("name", nargs="?",
                   help="scenario name or TOML file (with 'show'); layout YAML (with 'import')")
    p.add_argument("--base", default=DEFAULT_SCENARIO,
                   help=f"with 'import': scenario whose margins, grid spacing, controller and "
                   f"signals are kept (default: {DEFAULT_SCENARIO})")
    p.add_argument("-o", "--output", type=Path, metavar="OUT.toml",
                   help="with 'import': write the scenario here (default: print it)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.action == "show":
        print(scenario_to_toml(load_scenario(args.name or DEFAULT_SCENARIO)), end="")
        return 0
    if args.action == "import":
        return _import(args)
    width = max(len(n) for n in BUILTIN_SCENARIOS)
    for name, description in BUILTIN_SCENARIOS.items():
        mark = " (default)" if name == DEFAULT_SCENARIO else ""
        print(f"{name:<{width}}  {description}{mark}")
    return 0


def _import(args: argparse.Namespace) -> int:
    if not args.name:
        print("wfdmpc scenarios import: give the layout file, e.g. 'wfdmpc scenarios import "
              "farm.yaml -o farm.toml'", file=sys.stderr)
        return 2
    result = import_layout(Path(args.name), args.base)
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    text = scenario_to_toml(result.scenario)
    if args.output:
        args.output.write_text(text)
        print(f"scenario '{result.scenario.name}' written to {args.output}", file=sys.stderr)
    else:
        print(text, end="")
    return 0
