"""The farm QP (docs/design.md §4) solved by Clarabel's own Python API (the "centralized" method).

The sparse conic form comes from :mod:`wfdmpc.qp.clarabel_assembly`. The solver is built on the
first step; later steps change only values, pushed with ``DefaultSolver.update`` (which needs
presolve off and no dropped structural zeros) so the KKT symbolic factorisation is reused.
``rebuild=True`` constructs a new solver each step instead (kept to measure the difference).
Clarabel is an interior-point method and has no warm start: ``warm`` is accepted and ignored.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np

from wfdmpc.qp.clarabel_assembly import FarmConicForm
from wfdmpc.qp.diagnose import infeasibility_reason
from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus
from wfdmpc.qp.prediction import objective_SI
from wfdmpc.qp.scaling import (
    CLARABEL_ROBUST,
    CLARABEL_TOLERANCES,
    COST_SCALE,
    ScaledStep,
    check_step,
)
from wfdmpc.qp.status import from_clarabel

# Measured on the 64-turbine, M = 10 benchmark (``wfdmpc bench mpc``), against a 1e-13 solution:
# iterative refinement off: 16 -> 10 ms at the same accuracy; equilibration off: 14 -> 10
# iterations (the MW/MN scaling already balances the data). presolve must be off (and no structural
# zeros dropped) for in-place data updates.
DEFAULT_SETTINGS: dict[str, object] = {
    "verbose": False,
    "presolve_enable": False,
    "input_sparse_dropzeros": False,
    "chordal_decomposition_enable": False,
    "iterative_refinement_enable": False,
    "equilibrate_enable": False,
    **CLARABEL_TOLERANCES,
}


class ClarabelFarmQP:
    """Direct Clarabel solver of the farm QP for fixed ``params`` and ``n_turbines``."""

    def __init__(self, params: QPParameters, n_turbines: int, *,
                 settings: dict | None = None, rebuild: bool = False,
                 fallback: bool = True) -> None:
        if n_turbines < 1:
            raise ValueError(f"n_turbines = {n_turbines} is out of range (allowed: ≥ 1)")
        self.params, self.n_turbines, self.rebuild = params, n_turbines, rebuild
        self.form = FarmConicForm(params, n_turbines)
        self.settings = _settings({**DEFAULT_SETTINGS, **(settings or {})})
        self._solver: clarabel.DefaultSolver | None = None
        # a second solver with CLARABEL_ROBUST, used when the fast one is not accurate
        self._robust = ClarabelFarmQP(params, n_turbines, settings={
            **(settings or {}), **CLARABEL_ROBUST}, rebuild=True, fallback=False) \
            if fallback else None

    def _load(self, step: ScaledStep) -> float:
        """Put the step's data into the solver; returns the cost constant (scaled units)."""
        form = self.form
        if self._solver is None or self.rebuild:
            data = form.conic_data(step)
            cones = [clarabel.ZeroConeT(data.n_zero), clarabel.NonnegativeConeT(data.n_nonneg)]
            self._solver = clarabel.DefaultSolver(data.P, data.q, data.A, data.b, cones,
                                                  self.settings)
            return data.constant
        self._solver.update(
            P=form.P_pattern.csc_values(form.P_values(step)), q=form.q_vector(step),
            A=form.A_pattern.csc_values(form.A_values(step)), b=form.b_vector(step))
        return form.constant(step)

    def solve(self, data: QPStepData, *, warm: QPSolution | None = None) -> QPSolution:
        """Solve the QP for one step's data. ``warm`` is ignored (interior point).

        If the fast settings do not end at an accurate optimum, the step is solved again with
        :data:`CLARABEL_ROBUST` (``info["fallback"]`` says so); an infeasible answer names the
        constraint that cannot be met (``info["infeasible_constraint"]``).
        """
        del warm
        first = self._solve_once(data)
        if first.status is SolveStatus.OPTIMAL or self._robust is None:
            return first
        second = self._robust.solve(data)
        second.solve_s += first.solve_s
        second.iterations += first.iterations
        second.info["fallback"] = f"first attempt: {first.info['solver_status']}"
        if second.status is SolveStatus.INFEASIBLE:
            second.info["infeasible_constraint"] = infeasibility_reason(self.params, data)
        return second

    def _solve_once(self, data: QPStepData) -> QPSolution:
        check_step(self.params, data, self.n_turbines)
        t0 = time.perf_counter()
        constant = self._load(ScaledStep.of(self.params, data))
        assert self._solver is not None  # _load built it
        result = self._solver.solve()
        solve_s = time.perf_counter() - t0
        status = from_clarabel(result.status)
        n, m = self.n_turbines, self.params.horizon
        if status.usable:
            ct = np.asarray(result.x[: n * m], dtype=float).reshape(n, m)
            objective = objective_SI(self.params, data, ct)
            solver_objective = (float(result.obj_val) + constant) * COST_SCALE
        else:
            ct = np.full((n, m), np.nan)
            objective = solver_objective = float("nan")
        return QPSolution(
            ct=ct, objective=objective, status=status, solve_s=solve_s,
            iterations=int(result.iterations),
            info={"method": "clarabel", "solver_status": str(result.status),
                  "objective_solver_SI": solver_objective,
                  "clarabel_solve_s": float(result.solve_time)})


def _settings(values: dict) -> clarabel.DefaultSettings:
    settings = clarabel.DefaultSettings()
    for key, value in values.items():
        if not hasattr(settings, key):
            raise ValueError(f"unknown Clarabel setting '{key}'")
        setattr(settings, key, value)
    return settings
