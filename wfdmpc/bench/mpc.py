"""``wfdmpc bench mpc --json``: time one farm-QP solve in a closed-loop-like sequence.

The sequence: N turbines on a grid behind each other (rotor speeds 6–9 m/s with a wake-like
deficit per row, slow fluctuations), ĉ(0) ≈ 1–2, P_ref ≈ 0.8 of the greedy power with a slowly
varying band. Each step feeds back ĉ(1) as the next ĉ(0) and c(0) as the next c(−1). The data
sequence is generated once with the reference method, then every method solves exactly the same
steps (built once, parameters updated), so their times and answers compare side by side.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData
from wfdmpc.qp.registry import make_solver

# Wake-like rotor-speed ratio per row along the flow (first row free stream), and the free
# stream's rotor-disk speed: speeds span ≈ 6.2–9 m/s as in a waked farm near rated.
_ROW_DEFICIT = (1.0, 0.80, 0.75, 0.73, 0.71, 0.70, 0.69, 0.69)
_U_FREE_MS = 9.0


def closed_loop_steps(params: QPParameters, n_turbines: int, steps: int, seed: int = 0,
                      reference_method: str = "centralized") -> list[QPStepData]:
    """The data of ``steps`` consecutive MPC steps, closing the loop through the C'_T filter."""
    rng = np.random.default_rng(seed)
    rows = np.arange(n_turbines) // max(1, round(math.sqrt(n_turbines)))
    ratio = np.asarray(_ROW_DEFICIT)[np.minimum(rows, len(_ROW_DEFICIT) - 1)]
    U_base = _U_FREE_MS * ratio * (1 + 0.03 * rng.standard_normal(n_turbines))
    ct_filtered = rng.uniform(1.0, 2.0, n_turbines)
    ct_prev = np.clip(ct_filtered + rng.uniform(-0.1, 0.1, n_turbines),
                      params.ct_min, params.ct_max)
    solver = make_solver(reference_method, params, n_turbines)
    a, m = params.lag_a, params.horizon
    fluct = np.zeros(n_turbines)
    out = []
    for t in range(steps):
        fluct = 0.95 * fluct + 0.3 * math.sqrt(1 - 0.95**2) * rng.standard_normal(n_turbines)
        U = U_base * (1 + 0.02 * fluct)
        greedy_W = float(np.sum(params.kappa_P * U**3 * params.ct_max))
        k = t + 1 + np.arange(m)
        p_ref_W = greedy_W * (0.8 + 0.05 * np.sin(2 * np.pi * k / 40.0))
        data = QPStepData(U_mps=U, ct_filtered=ct_filtered, ct_prev=ct_prev, p_ref_W=p_ref_W)
        out.append(data)
        sol = solver.solve(data)
        if not sol.status.usable:
            raise RuntimeError(f"reference solve failed at step {t}: {sol.status.value}")
        ct_filtered = a * ct_filtered + (1 - a) * sol.ct[:, 0]
        ct_prev = sol.ct[:, 0].copy()
    return out


def run_benchmark(n_turbines: int = 64, horizon: int = 10, steps: int = 60, skip: int = 5,
                  methods: tuple[str, ...] = ("centralized", "clarabel_rebuild", "cvxpy"),
                  ) -> dict:
    """Median solve time per method on the same closed-loop data; the first is the default."""
    params = QPParameters(horizon=horizon, w=1e3, s=0.5)
    sequence = closed_loop_steps(params, n_turbines, steps)
    solvers = {method: _make(method, params, n_turbines) for method in methods}
    times = {method: [] for method in methods}
    iters = {method: [] for method in methods}
    cts = {method: [] for method in methods}
    # Interleaved per step, so that load from other processes hits every method alike.
    for data in sequence:
        for method, solver in solvers.items():
            t0 = time.perf_counter()
            sol = solver.solve(data)
            times[method].append(time.perf_counter() - t0)
            iters[method].append(sol.iterations)
            cts[method].append(sol.ct)
    results = {method: {"solve_s_median": float(np.median(times[method][skip:])),
                        "solve_s_max": float(np.max(times[method][skip:])),
                        "iterations_median": float(np.median(iters[method][skip:]))}
               for method in methods}
    answers = {method: np.stack(cts[method][skip:]) for method in methods}
    first = methods[0]
    out = {"turbines": n_turbines, "horizon": horizon,
           "solve_s_median": results[first]["solve_s_median"], "method": first,
           "steps": steps, "excluded_first": skip, "w": params.w, "s": params.s,
           "methods": {k: v["solve_s_median"] for k, v in results.items()},
           "details": results}
    for method in methods[1:]:
        out["details"][method]["max_abs_ct_diff_vs_" + first] = float(
            np.max(np.abs(answers[method] - answers[first])))
        out["details"][method]["ratio_to_" + first] = (
            results[method]["solve_s_median"] / results[first]["solve_s_median"])
    return out


def _make(method: str, params: QPParameters, n_turbines: int):
    if method == "clarabel_rebuild":  # the same solver without the in-place update path
        from wfdmpc.qp.clarabel_qp import ClarabelFarmQP
        return ClarabelFarmQP(params, n_turbines, rebuild=True)
    return make_solver(method, params, n_turbines)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mpc", help="median time of one farm-QP solve in a closed-loop sequence")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--turbines", type=int, default=64)
    p.add_argument("--horizon", type=int, default=10)
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--methods", default="centralized,clarabel_rebuild,cvxpy",
                   help="comma-separated; the first one's median is solve_s_median")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    methods = tuple(m for m in args.methods.split(",") if m)
    result = run_benchmark(args.turbines, args.horizon, args.steps, methods=methods)
    print(json.dumps(result))
    return 0
