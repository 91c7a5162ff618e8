"""Counts of C'_T commands that break the QP's box and rate constraints (docs/design.md §4)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from wfdmpc.metrics._arrays import series_2d

# Commands within this of a bound are not violations: the solver returns the bound up to
# its own tolerance (and the comparison is on C'_T, which is of order 1).
CT_TOLERANCE = 1e-9


def ct_bound_violations(ct_cmd: ArrayLike, ct_min: float, ct_max: float,
                        tol: float = CT_TOLERANCE) -> int:
    """Number of entries of ``ct_cmd`` (T, N) outside ``[ct_min − tol, ct_max + tol]``."""
    c = series_2d(ct_cmd, "ct_cmd")
    return int(np.count_nonzero((c < ct_min - tol) | (c > ct_max + tol)))


def ct_rate_violations(ct_cmd: ArrayLike, dct_max: float, tol: float = CT_TOLERANCE) -> int:
    """Number of (step, turbine) pairs with ``|c(t) − c(t−1)| > dct_max + tol``, t = 1..T−1.

    The first recorded command has no predecessor in the array and is not counted.
    """
    c = series_2d(ct_cmd, "ct_cmd")
    return int(np.count_nonzero(np.abs(np.diff(c, axis=0)) > dct_max + tol))
