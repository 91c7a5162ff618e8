"""Input checks shared by the metrics: shapes and finite values, with the argument's name."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def series_2d(x: ArrayLike, name: str, min_steps: int = 1) -> NDArray[np.float64]:
    """``x`` as a finite float array of shape (T, N) with T ≥ ``min_steps``."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{name} must have shape (T, N); got shape {a.shape}")
    if a.shape[0] < min_steps or a.shape[1] < 1:
        raise ValueError(f"{name} needs at least {min_steps} time steps and 1 turbine; got "
                         f"shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a


def series_1d(x: ArrayLike, name: str, steps: int) -> NDArray[np.float64]:
    """``x`` as a finite float array of shape (steps,)."""
    a = np.asarray(x, dtype=float)
    if a.shape != (steps,):
        raise ValueError(f"{name} must have shape ({steps},); got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a
