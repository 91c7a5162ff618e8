"""Farm-QP solvers by method name: one table, duplicates impossible, typos get a suggestion.

Every solver has the same contract::

    solver = make_solver(method, params, n_turbines)   # set up once per run
    solution = solver.solve(data, warm=previous)         # QPStepData -> QPSolution

Entries are import paths so that a method's dependencies load only when it is used.
"""

from __future__ import annotations

import difflib
import importlib
from typing import Protocol

from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData


class FarmQPSolver(Protocol):
    """A solver of the farm QP of docs/design.md §4 for a fixed turbine count and parameters."""

    def solve(self, data: QPStepData, *, warm: QPSolution | None = None) -> QPSolution: ...


# method -> "module:Class"; the class is constructed as Class(params, n_turbines).
SOLVER_METHODS: dict[str, str] = {
    "centralized": "wfdmpc.qp.clarabel_qp:ClarabelFarmQP",
    "clarabel": "wfdmpc.qp.clarabel_qp:ClarabelFarmQP",
    "cvxpy": "wfdmpc.qp.cvxpy_qp:CvxpyFarmQP",
    "admm": "wfdmpc.admm.inprocess:InProcessADMM",
}


def make_solver(method: str, params: QPParameters, n_turbines: int) -> FarmQPSolver:
    """Construct the solver registered as ``method``."""
    target = SOLVER_METHODS.get(method)
    if target is None:
        close = difflib.get_close_matches(method, list(SOLVER_METHODS), n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ValueError(
            f"unknown QP method '{method}' (allowed: {', '.join(SOLVER_METHODS)}).{hint}")
    module, _, cls = target.partition(":")
    return getattr(importlib.import_module(module), cls)(params, n_turbines)
