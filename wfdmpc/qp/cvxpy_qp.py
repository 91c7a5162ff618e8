"""The farm QP (docs/design.md §4) as a parametrised cvxpy problem solved by Clarabel.

Built once per run; each step only assigns parameter values. The problem is DPP (asserted), so
cvxpy compiles it once and later solves skip canonicalisation. Products of data (κ_P U_i³ times
the filter response) are precomputed into parameters so that every parameter multiplies a
parameter-free expression, which is what DPP requires. The mean thrust F̄(k) is a variable with
an equality constraint: writing it inline couples every pair of turbines and is ~20× slower.
Units inside: MW, MN, cost / 1e12 (see :mod:`wfdmpc.qp.scaling`).
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from wfdmpc.qp.diagnose import infeasibility_reason
from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus
from wfdmpc.qp.prediction import lag_matrices, objective_SI, rated_ct_bound
from wfdmpc.qp.scaling import (
    CLARABEL_ROBUST,
    CLARABEL_TOLERANCES,
    COST_SCALE,
    UNIT_W,
    ScaledStep,
    ScaledWeights,
    check_step,
    p_rated_MW,
)
from wfdmpc.qp.status import from_cvxpy

CVXPY_LAST_GAP = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}


class CvxpyFarmQP:
    """cvxpy + Clarabel solver of the farm QP for fixed ``params`` and ``n_turbines``.

    Clarabel is an interior-point method and cannot be warm-started: ``warm`` is accepted for the
    common solver contract and ignored.
    """

    def __init__(self, params: QPParameters, n_turbines: int,
                 solver_options: dict | None = None) -> None:
        if n_turbines < 1:
            raise ValueError(f"n_turbines = {n_turbines} is out of range (allowed: ≥ 1)")
        self.params, self.n_turbines = params, n_turbines
        self.solver_options = {"verbose": False, **CLARABEL_TOLERANCES, **(solver_options or {})}
        n, m = n_turbines, params.horizon
        a_pow, L = lag_matrices(params)
        self._a_pow = a_pow
        weights = ScaledWeights.of(params)

        self.c = cp.Variable((n, m), name="ct")
        # Per-turbine gains broadcast over the horizon (DPP: parameter * parameter-free expr).
        self.power_gain = cp.Parameter((n, m), name="power_gain_MW", nonneg=True)
        self.thrust_gain = cp.Parameter((n, m), name="thrust_gain_MN", nonneg=True)
        self.power_free = cp.Parameter((n, m), name="power_free_MW")  # κ_P U³ a^k ĉ(0), k ≥ 1
        self.thrust_free = cp.Parameter((n, m + 1), name="thrust_free_MN")  # k = 0..M
        self.ct_prev = cp.Parameter((n, 1), name="ct_prev")
        self.p_ref = cp.Parameter(m, name="p_ref_MW")

        # Differences along the horizon as constant matrices (also valid for M = 1):
        # dct(k) = c(k) − c(k−1) with c(−1) from the data, k = 0..M−1.
        diff_c = np.eye(m) - np.eye(m, k=1)  # right-multiplies (N, M) commands
        first = np.eye(1, m)  # selects k = 0
        diff_k = np.eye(m + 1, m, k=-1) - np.eye(m + 1, m)  # (M+1, M): X(k) − X(k−1), k = 1..M
        forced = self.c @ L[1:].T  # filter response to the commands, k = 1..M
        power = cp.multiply(self.power_gain, forced) + self.power_free
        thrust = cp.multiply(self.thrust_gain, forced) + self.thrust_free[:, 1:]
        dthrust = (cp.multiply(self.thrust_gain, self.c @ (L[1:] - L[:-1]).T)
                   + self.thrust_free @ diff_k)
        dct = self.c @ diff_c - self.ct_prev @ first

        cost = weights.r * cp.sum_squares(dct)
        if weights.q > 0:
            cost += weights.q * cp.sum_squares(self.p_ref - cp.sum(power, axis=0))
        if weights.w_dynamic > 0:
            cost += weights.w_dynamic * cp.sum_squares(dthrust)
        constraints = [self.c >= params.ct_min, self.c <= params.ct_max,
                       cp.abs(dct) <= params.dct_max]
        if weights.w_equalise > 0:
            mean_thrust = cp.Variable(m, name="mean_thrust_MN")
            constraints.append(mean_thrust == cp.sum(thrust, axis=0) / n)
            spread = thrust - np.ones((n, 1)) @ cp.reshape(mean_thrust, (1, m), order="C")
            cost += weights.w_equalise * cp.sum_squares(spread)
        self.power_cap = None
        if p_rated_MW(params) is not None:
            # P_i(k) ≤ κ_P U³ · bound(k): the rated cap, loosened where a gust makes it
            # unreachable (rated_ct_bound, shared by every solver)
            self.power_cap = cp.Parameter((n, m), name="power_cap_MW")
            constraints.append(power <= self.power_cap)
        self.problem = cp.Problem(cp.Minimize(cost), constraints)
        assert self.problem.is_dpp(), "farm QP must be DPP so that cvxpy compiles it once"

    def _assign(self, data: QPStepData) -> None:
        step = ScaledStep.of(self.params, data)
        m = self.params.horizon
        ones = np.ones((1, m))
        self.power_gain.value = step.power_gain_MW[:, None] * ones
        self.thrust_gain.value = step.thrust_gain_MN[:, None] * ones
        free = step.ct_filtered[:, None] * self._a_pow[None, :]
        self.power_free.value = step.power_gain_MW[:, None] * free[:, 1:]
        self.thrust_free.value = step.thrust_gain_MN[:, None] * free
        self.ct_prev.value = step.ct_prev[:, None]
        self.p_ref.value = step.p_ref_MW
        if self.power_cap is not None:
            bound = rated_ct_bound(self.params, step.power_gain_MW * UNIT_W, step.ct_filtered,
                                   step.ct_prev)
            assert bound is not None  # params carry the cap
            self.power_cap.value = step.power_gain_MW[:, None] * np.minimum(bound, 1e6)

    def _run(self, options: dict) -> tuple[SolveStatus, str]:
        try:
            self.problem.solve(solver=cp.CLARABEL, **options)
        except cp.error.SolverError as err:
            return SolveStatus.ERROR, str(err)
        return from_cvxpy(self.problem.status), ""

    def solve(self, data: QPStepData, *, warm: QPSolution | None = None) -> QPSolution:
        """Solve the QP for one step's data. ``warm`` is ignored (interior point)."""
        del warm
        check_step(self.params, data, self.n_turbines)
        self._assign(data)
        t0 = time.perf_counter()
        status, message = self._run(self.solver_options)
        fallback = ""
        # see CLARABEL_ROBUST; through cvxpy's own reformulation the 1e-12 gap is sometimes out
        # of reach ("inaccurate" with a reference ten times the farm's power): last, 1e-10
        for extra in (CLARABEL_ROBUST, {**CLARABEL_ROBUST, **CVXPY_LAST_GAP}):
            if status is SolveStatus.OPTIMAL:
                break
            fallback += f"attempt: {self.problem.status or message}; "
            status, message = self._run({**self.solver_options, **extra})
        solve_s = time.perf_counter() - t0
        stats = self.problem.solver_stats
        iterations = int(stats.num_iters or 0) if stats is not None else 0
        ct = self.c.value
        if ct is None or not status.usable:
            ct = np.full((self.n_turbines, self.params.horizon), np.nan)
            objective = float("nan")
        else:
            ct = np.asarray(ct, dtype=float).copy()
            objective = objective_SI(self.params, data, ct)
        info = {"method": "cvxpy", "solver_status": str(self.problem.status),
                "objective_solver_SI": (float(self.problem.value) * COST_SCALE
                                        if status.usable else float("nan"))}
        if message:
            info["message"] = message
        if fallback:
            info["fallback"] = fallback
        if status is SolveStatus.INFEASIBLE:
            info["infeasible_constraint"] = infeasibility_reason(self.params, data)
        return QPSolution(ct=ct, objective=objective, status=status, solve_s=solve_s,
                          iterations=iterations, info=info)
