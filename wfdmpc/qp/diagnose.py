"""Why a farm-QP instance is infeasible, in words naming the constraint and the turbine.

The QP's constraints are per turbine: the box ct_min ≤ c(k) ≤ ct_max, the rate limit
|c(k) − c(k−1)| ≤ dct_max with c(−1) from the data, and the rated cap, which
:func:`~wfdmpc.qp.prediction.rated_ct_bound` loosens to what the fastest allowed decrease
reaches, so it can never make the QP infeasible by itself. Box and rate together are feasible
exactly when every c(−1) lies within one step of the box: c(−1) ∈ [ct_min − dct_max,
ct_max + dct_max] (then c(0) = clip(c(−1)) and holding it meets both at every k).
"""

from __future__ import annotations

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData


def infeasibility_reason(params: QPParameters, data: QPStepData) -> str:
    """The constraint that cannot be met (first turbine that breaks it, counted from WT1)."""
    lo, hi = params.ct_min - params.dct_max, params.ct_max + params.dct_max
    prev = np.asarray(data.ct_prev, dtype=float)
    bad = np.flatnonzero((prev < lo) | (prev > hi))
    if bad.size:
        i = int(bad[0])
        return (f"rate limit with the C'_T box: WT{i + 1} has c(-1) = {prev[i]:g}, more than "
                f"dct_max = {params.dct_max:g} outside [ct_min, ct_max] = [{params.ct_min:g}, "
                f"{params.ct_max:g}], so no command c(0) meets both (allowed c(-1): "
                f"[{lo:g}, {hi:g}]; {bad.size} turbine(s) affected)")
    return ("none of the QP's constraints is contradictory for these data (box, rate limit and "
            "the loosened rated cap are all satisfiable): the solver's infeasibility verdict is "
            "numerical")
