"""PJM regulation performance score (PJM Manual 12, "Performance Score"), as implemented here.

PJM scores how well a resource's response follows its regulation signal with three scores in
[0, 1] and their mean, ``composite = (accuracy + delay + precision) / 3``. What this module does:

1. Signals. ``signal = P_ref`` and ``response = Σ_i P_i`` (W), both sampled every h. They are
   normalised as PJM's regulation signal is: ``x_n = (x − base)/band`` with ``base`` the mean of
   P_ref over the window and ``band = max |P_ref − base|`` unless given (e.g. the built-in
   command's ``0.8·P_avail`` and ``0.1·P_avail``), so the signal spans [−1, 1].
2. Sampling. PJM scores on 10-second samples: both are taken at t = 0, 10, 20, … s (linear
   interpolation on the h grid, exact when 10/h is an integer).
3. Accuracy and delay, on moving 5-minute windows. For every 10-s sample k whose 5-minute window
   of the signal ``[k, k+30]`` lies inside the run, and every delay δ = 0, 10, …, 300 s for which
   the shifted response ``[k+δ, k+δ+30]`` also does, compute the Pearson correlation
   ``ρ(δ)`` (0 when either segment is constant) and ``delay(δ) = (300 s − max(δ − 10 s, 0))/300 s``
   (PJM's ``|(δ − 5 min)/5 min|`` with its 10-second allowance for signal latency). The pair
   with the largest ``ρ + delay`` gives the window's accuracy ``max(ρ, 0)`` and delay score.
   Accuracy and delay are the means over the windows. Near the end of the run fewer delays fit;
   those windows are scored on the delays that do.
4. Precision: ``1 − mean_k |resp_n(k) − sig_n(k)| / mean_k |sig_n(k)|`` over all 10-s samples of
   the run (no shift), clipped to [0, 1].

Differences from PJM's settlement: one window of arbitrary length instead of clock hours, and no
special rule for a signal with a tiny standard deviation. The score is undefined (``None``) when
the run is shorter than 5 minutes or the reference does not move (``band = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

PJM_SAMPLE_S = 10.0
PJM_WINDOW_S = 300.0  # correlation window and largest delay tested
PJM_LATENCY_S = 10.0  # signal propagation delay PJM does not count against the resource


@dataclass(frozen=True)
class PjmScore:
    """The three scores and the composite (all in [0, 1]); ``delay_s``: mean best delay."""

    accuracy: float
    delay: float
    precision: float
    composite: float
    delay_s: float


def _pearson(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    da, db = a - a.mean(), b - b.mean()
    den = math.sqrt(float(np.dot(da, da)) * float(np.dot(db, db)))
    return float(np.dot(da, db)) / den if den > 0.0 else 0.0


def pjm_performance_score(signal_W: ArrayLike, response_W: ArrayLike, h_s: float, *,
                          base_W: float | None = None,
                          band_W: float | None = None) -> PjmScore | None:
    """PJM-style performance of ``response_W`` following ``signal_W`` (both (T,), every h_s)."""
    sig = np.asarray(signal_W, dtype=float)
    resp = np.asarray(response_W, dtype=float)
    if sig.ndim != 1 or resp.shape != sig.shape:
        raise ValueError(f"signal_W and response_W must have the same shape (T,); got "
                         f"{sig.shape} and {resp.shape}")
    if not (np.all(np.isfinite(sig)) and np.all(np.isfinite(resp))):
        raise ValueError("signal_W and response_W must be finite")
    if not (math.isfinite(h_s) and h_s > 0.0):
        raise ValueError(f"h_s must be a finite number > 0; got {h_s}")
    base = float(np.mean(sig)) if base_W is None else float(base_W)
    band = float(np.max(np.abs(sig - base))) if band_W is None else float(band_W)
    duration_s = (sig.size - 1) * h_s
    if band <= 0.0 or duration_s < PJM_WINDOW_S:
        return None
    t_h = np.arange(sig.size) * h_s
    t10 = np.arange(0.0, duration_s + 1e-9 * duration_s, PJM_SAMPLE_S)
    s = (np.interp(t10, t_h, sig) - base) / band
    r = (np.interp(t10, t_h, resp) - base) / band
    w = round(PJM_WINDOW_S / PJM_SAMPLE_S)  # samples per window (window has w + 1 points)
    n = s.size
    delays = np.arange(w + 1) * PJM_SAMPLE_S
    delay_score = (PJM_WINDOW_S - np.maximum(delays - PJM_LATENCY_S, 0.0)) / PJM_WINDOW_S
    acc, dly, dly_s = [], [], []
    for k in range(n - w):
        best = (-math.inf, 0.0, 0.0, 0.0)
        for j in range(min(w, n - 1 - w - k) + 1):
            rho = _pearson(s[k:k + w + 1], r[k + j:k + j + w + 1])
            if rho + delay_score[j] > best[0]:
                best = (rho + delay_score[j], max(rho, 0.0), float(delay_score[j]),
                        float(delays[j]))
        acc.append(best[1])
        dly.append(best[2])
        dly_s.append(best[3])
    mean_abs = float(np.mean(np.abs(s)))
    precision = 1.0 - float(np.mean(np.abs(r - s))) / mean_abs if mean_abs > 0.0 else 0.0
    precision = min(max(precision, 0.0), 1.0)
    accuracy, delay = float(np.mean(acc)), float(np.mean(dly))
    return PjmScore(accuracy, delay, precision, (accuracy + delay + precision) / 3.0,
                    float(np.mean(dly_s)))
