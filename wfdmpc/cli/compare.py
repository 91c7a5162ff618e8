"""``wfdmpc compare [SCENARIO] --out DIR``: centralized and distributed side by side.

Both runs use the same scenario, seeds and per-turbine estimators; they differ only in how the
farm QP is solved. Writes ``DIR/centralized/``, ``DIR/distributed/``, ``DIR/compare.json`` and
``DIR/compare.md``.
"""

from __future__ import annotations

import argparse
import json

from wfdmpc.cli.monitor import add_monitor_arguments, monitor_plan
from wfdmpc.cli.run import (
    add_distributed_arguments,
    add_out_arguments,
    add_scenario_arguments,
    scenario_from_args,
)
from wfdmpc.closedloop import run_closed_loop
from wfdmpc.io.rundir import prepare_run_dir
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch import run_distributed
from wfdmpc.metrics.compare_table import compare_markdown as markdown
from wfdmpc.metrics.compare_table import compare_table
from wfdmpc.signals.preflight import check_before_start


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run centralized and distributed on the same scenario")
    add_scenario_arguments(p)
    add_distributed_arguments(p)
    add_out_arguments(p, "SCENARIO-compare")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_monitor_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    central, distributed = scenario_from_args(args, "centralized"), \
        scenario_from_args(args, "distributed")
    check_before_start(central)
    plan = monitor_plan(args)
    out = prepare_run_dir(args.out, force=args.force, name=f"{central.name}-compare")
    cent = run_closed_loop(central, out / "centralized", progress=not args.quiet)
    dist = run_distributed(distributed, out / "distributed", progress=not args.quiet,
                           monitor=plan)
    table = compare_table(cent, dist)
    write_json_atomic(out / "compare.json", table)
    (out / "compare.md").write_text(markdown(table))
    print(markdown(table))
    print(json.dumps({"compare": str(out / "compare.json")}))
    return 0 if cent.get("status") == dist.get("status") == "complete" else 1
