"""Per-turbine state estimation (docs/design.md §4: replaces the paper's correction term)."""

from wfdmpc.estimator.settings import EstimatorSettings
from wfdmpc.estimator.turbine import Estimate, TurbineEstimator

__all__ = ["Estimate", "EstimatorSettings", "TurbineEstimator"]
