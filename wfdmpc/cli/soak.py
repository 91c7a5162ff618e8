"""``wfdmpc soak [SCENARIO] --duration S --seed K``: a distributed run under a seeded random fault
plan over links with 0.2 % loss, checked rule by rule (see :mod:`wfdmpc.launch.soak`).

Writes the run into DIR (``--out``, or a new ``runs/SCENARIO-soak-<UTC time>``), plus
``soak.json`` (the plan, the verdicts, wall time) and ``soak.png``. Exit 0 when every rule holds.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict

from wfdmpc.cli.run import add_out_arguments
from wfdmpc.config import DEFAULT_SCENARIO, load_scenario, with_overrides
from wfdmpc.config.argtypes import int_range, positive_float
from wfdmpc.io.rundir import prepare_run_dir
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch.soak import LINK_LOSS, SoakPlan, random_fault_plan, soak_checks
from wfdmpc.signals.preflight import check_before_start


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("soak", help="long distributed run under a seeded random fault plan over "
                       "lossy links, checked (violations, missed steps, gaps, records)")
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"built-in name or TOML file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--duration", type=positive_float, default=3600.0, metavar="S",
                   help="simulated seconds (default 3600)")
    p.add_argument("--seed", type=int_range(0, 2**31 - 1), default=0, help="seed of the plan "
                   "and of the link losses")
    p.add_argument("--every", type=positive_float, default=60.0, metavar="S",
                   help="mean simulated seconds between fault events (default 60)")
    p.add_argument("--loss", type=float, default=LINK_LOSS,
                   help=f"probability a transmission is lost and resent (default {LINK_LOSS})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (e.g. distributed.min_step_wall_s=0.3)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_out_arguments(p, "SCENARIO-soak")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wfdmpc.launch import run_distributed
    from wfdmpc.report.fig_soak import soak_figure

    scenario = with_overrides(load_scenario(args.scenario), [
        *args.set, f"run.duration_s={float(args.duration)!r}", 'control.mode="distributed"',
        f"distributed.link_loss={float(args.loss)!r}", f"distributed.link_seed={args.seed}"])
    check_before_start(scenario)
    plan = SoakPlan(seed=args.seed, every_s=args.every)
    faults = random_fault_plan(scenario.plant.turbines.count, scenario.run.duration_s, plan)
    out = prepare_run_dir(args.out, force=args.force, name=f"{scenario.name}-soak")
    wall0 = time.perf_counter()
    summary = run_distributed(scenario, out, progress=not args.quiet, faults=faults)
    wall_s = time.perf_counter() - wall0
    h = scenario.plant.time.h
    verdicts = soak_checks(out, summary, faults, h)
    fault_rows = [{"kind": f.kind, "turbine": f.number, "at_s": f.at_s,
                   "duration_s": f.duration_s} for f in faults]
    report = {"scenario": scenario.name, "duration_s": scenario.run.duration_s,
              "link_loss": args.loss, "plan": asdict(plan), "faults": fault_rows,
              "wall_s": wall_s, "ok": all(v.ok for v in verdicts if v.ok is not None),
              "verdicts": [asdict(v) for v in verdicts],
              "summary": {k: summary.get(k) for k in (
                  "status", "steps", "agents_dropped", "agents_rejoined", "verified_steps",
                  "max_ct_gap_vs_centralized", "steps_missed", "ct_bound_violations",
                  "ct_rate_violations", "step_wall_s_median", "step_wall_s_max")}}
    write_json_atomic(out / "soak.json", report)
    if (out / "verification.jsonl").exists():
        soak_figure(out, fault_rows, h, out / "soak.png",
                    f"soak: {scenario.name}, {scenario.run.duration_s:g} s, {len(faults)} faults,"
                    f" link loss {100 * args.loss:g} %")
    for v in verdicts:
        mark = "   " if v.ok is None else "ok " if v.ok else "BAD"
        print(f"{mark} {v.rule}: {v.detail}")
    print(json.dumps({"soak": str(out / "soak.json"), "ok": report["ok"], "wall_s": wall_s}))
    return 0 if report["ok"] else 1
