"""Damage-equivalent loads of the thrust by rainflow counting (ASTM E1049-85).

For each turbine, the thrust history F_i (N) is reduced to its reversals and counted with the
``rainflow`` package (full cycles count 1, the residue's half cycles 0.5). With the Wöhler
exponent m, the damage-equivalent load is the constant range that, repeated at 1 Hz over the
window, does the same Miner damage:

    DEL_i = (Σ_j n_j S_j^m / N_eq)^(1/m),   N_eq = (T − 1)·h   (seconds spanned by the samples)

S_j is the cycle range (peak to valley, N), n_j its count. The farm DEL reported by
:func:`wfdmpc.metrics.summarise` is the sum over turbines (per-turbine values are reported too).
"""

from __future__ import annotations

import math

import numpy as np
import rainflow
from numpy.typing import ArrayLike, NDArray

from wfdmpc.metrics._arrays import series_2d

WOHLER_EXPONENTS = (4, 10)  # steel tower/shaft-like (4) and composite blade-like (10)


def damage_equivalent_load_N(F_N: ArrayLike, h_s: float, m: float) -> NDArray[np.float64]:
    """Per-turbine DEL (N, shape (N,)) of ``F_N`` (T, N) sampled every ``h_s``; needs T ≥ 2."""
    if not (math.isfinite(h_s) and h_s > 0.0):
        raise ValueError(f"h_s must be a finite number > 0; got {h_s}")
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f"Wöhler exponent m must be > 0; got {m}")
    F = series_2d(F_N, "F_N", min_steps=2)
    n_eq = (F.shape[0] - 1) * h_s
    out = np.empty(F.shape[1])
    for i in range(F.shape[1]):
        # scale to the largest range first so S^m stays well inside float range for m = 10
        scale = float(np.ptp(F[:, i]))
        if scale == 0.0:
            out[i] = 0.0
            continue
        damage = sum(n * (rng / scale) ** m
                     for rng, _mean, n, _i0, _i1 in rainflow.extract_cycles(F[:, i]))
        out[i] = scale * (damage / n_eq) ** (1.0 / m)
    return out
