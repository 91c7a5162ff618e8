"""``wfdmpc compare [SCENARIO] --out DIR``: centralized and distributed side by side.

Both runs use the same scenario, seeds and per-turbine estimators; they differ only in how the
farm QP is solved. Writes ``DIR/centralized/``, ``DIR/distributed/``, ``DIR/compare.json`` and
``DIR/compare.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wfdmpc.cli.run import add_distributed_arguments, add_scenario_arguments, scenario_from_args
from wfdmpc.closedloop import run_closed_loop
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch import run_distributed

# (summary key, label, unit scale, unit) — the rows of the table
ROWS = [
    ("rms_tracking_error_W", "RMS tracking error", 1e-6, "MW"),
    ("dF_N", "dF (dynamic load)", 1e-3, "kN"),
    ("eF_N", "eF (load spread)", 1e-3, "kN"),
    ("del_m4_N", "DEL, m = 4", 1e-3, "kN"),
    ("del_m10_N", "DEL, m = 10", 1e-3, "kN"),
    ("ct_bound_violations", "C'_T bound violations", 1, ""),
    ("ct_rate_violations", "C'_T rate violations", 1, ""),
    ("mpc_solve_s_median", "control time per step, median", 1e3, "ms"),
    ("wall_s", "wall time of the run", 1, "s"),
]
DISTRIBUTED_ONLY = ["agent_processes", "admm_iterations_mean", "admm_iterations_max",
                    "max_ct_gap_vs_centralized", "max_rel_objective_gap", "verified_steps",
                    "step_wall_s_median", "step_wall_s_max", "messages_total",
                    "rss_MB_per_agent"]


def compare_table(cent: dict, dist: dict) -> dict:
    rows = []
    for key, label, scale, unit in ROWS:
        a, b = cent.get(key), dist.get(key)
        rel = (b - a) / abs(a) if isinstance(a, int | float) and isinstance(b, int | float) \
            and a else None
        rows.append({"key": key, "label": label, "unit": unit, "centralized": a,
                     "distributed": b, "relative_difference": rel, "scale": scale})
    return {"scenario": cent.get("scenario"), "rows": rows,
            "distributed_only": {k: dist.get(k) for k in DISTRIBUTED_ONLY}}


def markdown(table: dict) -> str:
    lines = [f"# Centralized vs distributed: {table['scenario']}", "",
             "| metric | centralized | distributed | difference |", "|---|---:|---:|---:|"]
    for r in table["rows"]:
        def fmt(v, r=r):
            return "–" if v is None else f"{v * r['scale']:.4g} {r['unit']}".strip()
        rel = r["relative_difference"]
        lines.append(f"| {r['label']} | {fmt(r['centralized'])} | {fmt(r['distributed'])} | "
                     f"{'–' if rel is None else f'{100 * rel:+.3f} %'} |")
    lines += ["", "| distributed only | value |", "|---|---:|"]
    for k, v in table["distributed_only"].items():
        lines.append(f"| {k} | {'–' if v is None else f'{v:.4g}'} |")
    return "\n".join(lines) + "\n"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run centralized and distributed on the same scenario")
    add_scenario_arguments(p)
    add_distributed_arguments(p)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    cent = run_closed_loop(scenario_from_args(args, "centralized"), out / "centralized",
                           progress=not args.quiet)
    dist = run_distributed(scenario_from_args(args, "distributed"), out / "distributed",
                           progress=not args.quiet)
    table = compare_table(cent, dist)
    write_json_atomic(out / "compare.json", table)
    (out / "compare.md").write_text(markdown(table))
    print(markdown(table))
    print(json.dumps({"compare": str(out / "compare.json")}))
    return 0 if cent.get("status") == dist.get("status") == "complete" else 1
