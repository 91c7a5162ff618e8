"""Built-in regulation signal: a RegD-like band-limited random signal in [−1, 1], held.

PJM's RegD is a fast, roughly zero-mean dispatch signal in [−1, 1] that the resource must follow.
We imitate its statistics, not its exact algorithm: white Gaussian noise drawn once per hold
interval goes through two cascaded first-order low-passes with corner ``bandwidth_Hz`` (exact
discretisation at the hold step), is normalised by its stationary standard deviation, scaled so
that the standard deviation of ``r`` is :data:`REGD_STD` and clipped to [−1, 1] (about 1 % of
the samples saturate, as a real RegD signal does at its limits). The filter starts in its
stationary distribution, so there is no start-up transient, and the first n values do not depend
on how many are drawn (a longer run extends a shorter one).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_discrete_lyapunov

REGD_STD = 0.4  # standard deviation of r before clipping (clipping at 2.5 σ)


def regd_like_signal(n_holds: int, *, hold_s: float, bandwidth_Hz: float,
                     seed: int) -> NDArray[np.float64]:
    """``r_j`` (shape (n_holds,), in [−1, 1]) for the hold intervals [j·hold_s, (j+1)·hold_s)."""
    if n_holds < 1:
        raise ValueError(f"n_holds must be ≥ 1; got {n_holds}")
    if not (math.isfinite(hold_s) and hold_s > 0.0):
        raise ValueError(f"hold_s must be a finite number > 0; got {hold_s}")
    if not (math.isfinite(bandwidth_Hz) and bandwidth_Hz > 0.0):
        raise ValueError(f"bandwidth_Hz must be a finite number > 0; got {bandwidth_Hz}")
    a = math.exp(-2.0 * math.pi * bandwidth_Hz * hold_s)
    # state s = [x1, x2]: x1_{j+1} = a x1_j + (1−a) w_j ; x2_{j+1} = a x2_j + (1−a) x1_{j+1}
    Phi = np.array([[a, 0.0], [(1.0 - a) * a, a]])
    G = np.array([1.0 - a, (1.0 - a) ** 2])
    P = solve_discrete_lyapunov(Phi, np.outer(G, G))  # stationary covariance, unit white noise
    rng = np.random.default_rng(seed)
    s = np.linalg.cholesky(P) @ rng.standard_normal(2)
    w = rng.standard_normal(n_holds)
    out = np.empty(n_holds)
    for j in range(n_holds):
        out[j] = s[1]
        s = Phi @ s + G * w[j]
    return np.clip(out * (REGD_STD / math.sqrt(P[1, 1])), -1.0, 1.0)


def held_value(values: NDArray[np.float64], t_s: NDArray[np.float64] | float,
               hold_s: float) -> NDArray[np.float64]:
    """Zero-order hold: ``values[floor(t / hold_s)]`` (times past the end take the last value)."""
    t = np.asarray(t_s, dtype=float)
    # a tiny tolerance so that t = j·hold_s computed in floating point lands in interval j
    idx = np.floor(t / hold_s + 1e-9).astype(int)
    return values[np.clip(idx, 0, values.size - 1)]
