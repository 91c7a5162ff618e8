"""``wfdmpc scenarios [show NAME]``: list the built-in scenarios or print one as TOML."""

from __future__ import annotations

import argparse

from wfdmpc.config import BUILTIN_SCENARIOS, DEFAULT_SCENARIO, load_scenario, scenario_to_toml


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list built-in scenarios; 'show NAME' prints one as TOML")
    p.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    p.add_argument("name", nargs="?", help="scenario name or TOML file (with 'show')")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.action == "show":
        print(scenario_to_toml(load_scenario(args.name or DEFAULT_SCENARIO)), end="")
        return 0
    width = max(len(n) for n in BUILTIN_SCENARIOS)
    for name, description in BUILTIN_SCENARIOS.items():
        mark = " (default)" if name == DEFAULT_SCENARIO else ""
        print(f"{name:<{width}}  {description}{mark}")
    return 0
