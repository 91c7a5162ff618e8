"""Per-turbine state estimation (docs/design.md §4: replaces the paper's correction term).

The names load on first use (PEP 562): :mod:`wfdmpc.estimator.settings` alone does not import
the filter (filterpy, scipy.stats: 0.5 s of a role's start-up), which the plant never runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wfdmpc.lazy import lazy_attributes

if TYPE_CHECKING:
    from wfdmpc.estimator.settings import EstimatorSettings
    from wfdmpc.estimator.turbine import Estimate, TurbineEstimator

_LAZY: dict[str, str] = {
    "EstimatorSettings": "wfdmpc.estimator.settings", "Estimate": "wfdmpc.estimator.turbine",
    "TurbineEstimator": "wfdmpc.estimator.turbine",
}
__all__ = ["Estimate", "EstimatorSettings", "TurbineEstimator"]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)
