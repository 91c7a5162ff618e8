"""``wfdmpc mpc solve INSTANCE.json [--method M] [--json]``: solve one farm-QP instance.

The instance format is documented in :mod:`wfdmpc.qp.instance_json`. A refused instance exits
with code 2 and a message naming the key on stderr; an infeasible or failed solve prints its
status and exits with code 1.
"""

from __future__ import annotations

import argparse
import json
import sys

from wfdmpc.qp.instance_json import InstanceError, load_instance, solution_to_dict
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
