"""``wfdmpc mpc solve INSTANCE.json [--method M] [--json]``: solve one farm-QP instance;
``wfdmpc mpc export RUN_DIR --step K [--out FILE]``: the instance a run solved at step K.

The instance format is documented in :mod:`wfdmpc.qp.instance_json`. A refused instance exits
with code 2 and a message naming the key on stderr; an infeasible or failed solve prints its
status and exits with code 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from wfdmpc.config import load_scenario
from wfdmpc.control.params import qp_parameters
from wfdmpc.io.qp_steps import read_qp_step
from wfdmpc.qp.instance import QPStepData
from wfdmpc.qp.instance_json import (
    InstanceError,
    instance_to_dict,
    load_instance,
    solution_to_dict,
)
from wfdmpc.qp.prediction import constraint_violations
from wfdmpc.qp.registry import SOLVER_METHODS, make_solver


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mpc", help="solve one farm-QP (MPC) instance")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    s = actions.add_parser("solve", help="solve INSTANCE.json, print commands and J (SI)")
    s.add_argument("instance", help="JSON file with the keys of wfdmpc.qp.instance_json")
    s.add_argument("--method", default="centralized", choices=list(SOLVER_METHODS),
                   help="QP method (default: centralized)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=run_solve)
    e = actions.add_parser("export", help="write the QP instance a run solved at step K")
    e.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run directory")
    e.add_argument("--step", type=int, required=True, metavar="K",
                   help="control step (0-based, as in the run's records)")
    e.add_argument("--out", type=Path, metavar="FILE",
                   help="instance file to write (default: RUN_DIR/qp-step-K.json)")
    e.set_defaults(func=run_export)


def export_instance(run_dir: Path, step: int) -> tuple[dict, list[int]]:
    """The instance JSON of ``run_dir``'s step ``step`` and the turbines (0-based) of its
    rows: the scenario's QP parameters with the recorded data of that step."""
    rec = read_qp_step(run_dir, step)
    params = qp_parameters(load_scenario(Path(run_dir) / "scenario.toml"))
    data = QPStepData(U_mps=np.array(rec["U_mps"]), ct_filtered=np.array(rec["ct_filtered"]),
                      ct_prev=np.array(rec["ct_prev"]), p_ref_W=np.array(rec["p_ref_W"]))
    return instance_to_dict(params, data), rec["turbines"]


def run_export(args: argparse.Namespace) -> int:
    if args.step < 0:
        print(f"wfdmpc mpc export: --step {args.step} is out of range (allowed: ≥ 0)",
              file=sys.stderr)
        return 2
    try:
        instance, turbines = export_instance(args.run_dir, args.step)
    except (FileNotFoundError, KeyError) as err:
        print(f"wfdmpc mpc export: {err.args[0]}", file=sys.stderr)
        return 2
    out = args.out or Path(args.run_dir) / f"qp-step-{args.step}.json"
    out.write_text(json.dumps(instance, indent=1) + "\n")
    print(f"wrote {out}: the farm QP of step {args.step}; its rows are turbines "
          f"{', '.join(map(str, turbines))} (0-based)")
    return 0


def run_solve(args: argparse.Namespace) -> int:
    try:
        params, data = load_instance(args.instance)
    except InstanceError as err:
        print(f"wfdmpc mpc solve: {err}", file=sys.stderr)
        return 2
    solution = make_solver(args.method, params, data.turbines).solve(data)
    result = solution_to_dict(solution, args.method)
    if solution.status.usable:
        result["violations"] = constraint_violations(params, data, solution.ct)
    if "infeasible_constraint" in solution.info:
        result["infeasible_constraint"] = solution.info["infeasible_constraint"]
    if args.json:
        print(json.dumps(result))
    elif not solution.status.usable:
        why = result.get("infeasible_constraint") or solution.info.get("message", "")
        print(f"status {result['status']}: {why or 'no usable solution'} "
              f"({result['iterations']} iterations, {1e3 * result['solve_s']:.2f} ms)")
    else:
        print(f"status {result['status']}, J = {result['objective']} (SI), "
              f"{result['iterations']} iterations, {1e3 * result['solve_s']:.2f} ms")
        for i, row in enumerate(result["ct"] or []):
            print(f"WT{i + 1}: " + " ".join(f"{c:.4f}" for c in row))
    return 0 if solution.status.usable else 1
