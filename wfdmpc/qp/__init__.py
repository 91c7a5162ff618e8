"""The farm QP of docs/design.md §4: its data, its solvers, and its objective in SI units."""

from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus
from wfdmpc.qp.prediction import (
    constraint_violations,
    objective_SI,
    objective_terms_SI,
    predict,
    setpoints_W,
)

__all__ = ["QPParameters", "QPSolution", "QPStepData", "SolveStatus", "constraint_violations",
           "objective_SI", "objective_terms_SI", "predict", "setpoints_W"]
