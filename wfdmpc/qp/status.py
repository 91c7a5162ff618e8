"""Solver statuses mapped to :class:`SolveStatus`, in one place for every backend."""

from __future__ import annotations

from wfdmpc.qp.instance import SolveStatus

# Clarabel's SolverStatus names (str(status) gives the name).
_CLARABEL: dict[str, SolveStatus] = {
    "Solved": SolveStatus.OPTIMAL,
    "AlmostSolved": SolveStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolveStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolveStatus.INFEASIBLE,
    # The QP is bounded (box constraints, r > 0): dual infeasibility means broken data.
    "DualInfeasible": SolveStatus.ERROR,
    "AlmostDualInfeasible": SolveStatus.ERROR,
    "MaxIterations": SolveStatus.MAX_ITERATIONS,
    "MaxTime": SolveStatus.TIME_LIMIT,
    "NumericalError": SolveStatus.ERROR,
    "InsufficientProgress": SolveStatus.ERROR,
    "CallbackTerminated": SolveStatus.ERROR,
    "Unsolved": SolveStatus.ERROR,
}

# cvxpy's status strings (cvxpy.settings).
_CVXPY: dict[str, SolveStatus] = {
    "optimal": SolveStatus.OPTIMAL,
    "optimal_inaccurate": SolveStatus.OPTIMAL_INACCURATE,
    "infeasible": SolveStatus.INFEASIBLE,
    "infeasible_inaccurate": SolveStatus.INFEASIBLE,
    "unbounded": SolveStatus.ERROR,
    "unbounded_inaccurate": SolveStatus.ERROR,
    "infeasible_or_unbounded": SolveStatus.INFEASIBLE,
    "user_limit": SolveStatus.MAX_ITERATIONS,
    "solver_error": SolveStatus.ERROR,
}


def from_clarabel(status: object) -> SolveStatus:
    """Map a ``clarabel.SolverStatus`` (or its name) to :class:`SolveStatus`."""
    name = str(status).rsplit(".", 1)[-1]
    return _CLARABEL.get(name, SolveStatus.ERROR)


def from_cvxpy(status: str | None) -> SolveStatus:
    """Map a cvxpy ``problem.status`` string to :class:`SolveStatus`."""
    return _CVXPY.get(str(status), SolveStatus.ERROR)
