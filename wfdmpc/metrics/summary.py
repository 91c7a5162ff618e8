"""One call that turns a run's arrays into the JSON-ready metrics record (docs/design.md §7)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wfdmpc.metrics._arrays import series_1d, series_2d
from wfdmpc.metrics.constraints import ct_bound_violations, ct_rate_violations
from wfdmpc.metrics.fatigue import damage_equivalent_load_N
from wfdmpc.metrics.loads import dynamic_load_N, load_equalisation_N, rms_tracking_error_W
from wfdmpc.metrics.pjm import pjm_performance_score


def summarise(P_W: ArrayLike, F_N: ArrayLike, ct_cmd: ArrayLike, p_ref_W: ArrayLike,
              h_s: float, ct_min: float, ct_max: float, dct_max: float, *,
              pjm_base_W: float | None = None,
              pjm_band_W: float | None = None) -> dict[str, Any]:
    """Metrics of a window sampled every ``h_s``: P_W, F_N, ct_cmd (T, N); p_ref_W (T,).

    Keys (plain floats, ints and lists): ``rms_tracking_error_W``; ``dF_N``, ``eF_N`` (paper
    eqs. 14–15, sums over turbines) and per turbine ``dF_i_N``, ``eF_i_N``; damage-equivalent
    loads ``del_m4_N``, ``del_m10_N`` (sums over turbines) and per turbine ``del_m4_i_N``,
    ``del_m10_i_N``; ``ct_bound_violations``, ``ct_rate_violations`` (counts of (step, turbine)
    pairs); ``pjm_score`` (composite, or None when undefined) with its parts ``pjm_accuracy``,
    ``pjm_delay``, ``pjm_precision``. ``pjm_base_W``/``pjm_band_W`` set the normalisation of
    the PJM score (default: mean and largest excursion of P_ref; see :mod:`wfdmpc.metrics.pjm`).
    """
    P = series_2d(P_W, "P_W", min_steps=2)
    F = series_2d(F_N, "F_N", min_steps=2)
    c = series_2d(ct_cmd, "ct_cmd", min_steps=2)
    if F.shape != P.shape or c.shape != P.shape:
        raise ValueError(f"P_W, F_N and ct_cmd must have the same shape (T, N); got {P.shape}, "
                         f"{F.shape} and {c.shape}")
    ref = series_1d(p_ref_W, "p_ref_W", P.shape[0])
    dF, dF_i = dynamic_load_N(F)
    eF, eF_i = load_equalisation_N(F)
    del4 = damage_equivalent_load_N(F, h_s, 4)
    del10 = damage_equivalent_load_N(F, h_s, 10)
    pjm = pjm_performance_score(ref, P.sum(axis=1), h_s, base_W=pjm_base_W, band_W=pjm_band_W)
    return {
        "rms_tracking_error_W": rms_tracking_error_W(P, ref),
        "dF_N": dF, "eF_N": eF,
        "dF_i_N": [float(v) for v in dF_i], "eF_i_N": [float(v) for v in eF_i],
        "del_m4_N": float(np.sum(del4)), "del_m10_N": float(np.sum(del10)),
        "del_m4_i_N": [float(v) for v in del4], "del_m10_i_N": [float(v) for v in del10],
        "ct_bound_violations": ct_bound_violations(c, ct_min, ct_max),
        "ct_rate_violations": ct_rate_violations(c, dct_max),
        "pjm_score": None if pjm is None else pjm.composite,
        "pjm_accuracy": None if pjm is None else pjm.accuracy,
        "pjm_delay": None if pjm is None else pjm.delay,
        "pjm_precision": None if pjm is None else pjm.precision,
    }
