"""Run metrics: the paper's fatigue indices, tracking error, constraint counts, rainflow DELs and
the PJM performance score. Pure numpy on arrays of shape (T, N) sampled every h."""

from wfdmpc.metrics.constraints import ct_bound_violations, ct_rate_violations
from wfdmpc.metrics.fatigue import WOHLER_EXPONENTS, damage_equivalent_load_N
from wfdmpc.metrics.loads import dynamic_load_N, load_equalisation_N, rms_tracking_error_W
from wfdmpc.metrics.pjm import PjmScore, pjm_performance_score
from wfdmpc.metrics.summary import summarise

__all__ = [
    "WOHLER_EXPONENTS", "PjmScore", "ct_bound_violations", "ct_rate_violations",
    "damage_equivalent_load_N", "dynamic_load_N", "load_equalisation_N", "pjm_performance_score",
    "rms_tracking_error_W", "summarise",
]
