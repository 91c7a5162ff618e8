"""The paper's fatigue indices (eqs. 14–15, docs/design.md §7) and the tracking error.

Arrays are sampled every h: thrust ``F_N`` of shape (T, N) (time × turbine), in N.

- dynamic load ``dF_i = sqrt(mean_t (F_i(t) − F_i(t−1))²)`` over the T − 1 differences of the
  window (the paper's 900 differences of a 901-sample window), ``dF = Σ_i dF_i``;
- load equalisation ``eF_i = sqrt(mean_t (F_i(t) − F̄(t))²)`` over all T samples, with
  ``F̄(t) = mean_i F_i(t)``, ``eF = Σ_i eF_i``.

Neither depends on h (they are per-sample statistics, as in the paper).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wfdmpc.metrics._arrays import series_1d, series_2d


def dynamic_load_N(F_N: ArrayLike) -> tuple[float, NDArray[np.float64]]:
    """``(dF, dF_i)``: farm dynamic load (N) and per turbine (shape (N,)); needs T ≥ 2."""
    F = series_2d(F_N, "F_N", min_steps=2)
    return step_change_rms_N(np.diff(F, axis=0))


def step_change_rms_N(dF_steps_N: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """``(Σ_i rms_i, rms_i)`` of per-step thrust changes (T − 1, N) (N): the dynamic load's
    reduction, also for a part of the changes (e.g. the wind's share of them)."""
    per_turbine = np.sqrt(np.mean(np.asarray(dF_steps_N, dtype=float) ** 2, axis=0))
    return float(per_turbine.sum()), per_turbine


def load_equalisation_N(F_N: ArrayLike) -> tuple[float, NDArray[np.float64]]:
    """``(eF, eF_i)``: farm load spread (N) and per turbine (shape (N,))."""
    F = series_2d(F_N, "F_N")
    per_turbine = np.sqrt(np.mean((F - F.mean(axis=1, keepdims=True)) ** 2, axis=0))
    return float(per_turbine.sum()), per_turbine


def rms_tracking_error_W(P_W: ArrayLike, p_ref_W: ArrayLike) -> float:
    """``sqrt(mean_t (P_ref(t) − Σ_i P_i(t))²)`` (W); ``P_W`` (T, N), ``p_ref_W`` (T,)."""
    P = series_2d(P_W, "P_W")
    ref = series_1d(p_ref_W, "p_ref_W", P.shape[0])
    return float(np.sqrt(np.mean((ref - P.sum(axis=1)) ** 2)))
