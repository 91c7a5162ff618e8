"""The farm QP of DESIGN §4: its data, its solvers, and its objective in SI units."""

from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus

__all__ = ["QPParameters", "QPSolution", "QPStepData", "SolveStatus"]
