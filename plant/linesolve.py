"""Line Gauss–Seidel for the 5-point momentum systems (numba kernel).

System on a block of shape (nx, ny), boundary links already folded into the coefficients
(``aW[0]``, ``aE[-1]``, ``aS[:, 0]``, ``aN[:, -1]`` are zero)::

    aP x[i,j] - aE x[i+1,j] - aW x[i-1,j] - aN x[i,j+1] - aS x[i,j-1] = rhs[i,j]

Each sweep solves every x-column exactly in y (Thomas algorithm) while marching along x,
alternating forward (with the flow) and backward. With upwind convection of a flow going +x the
east links vanish outside recirculation, so one forward sweep is close to a direct solve; the
iteration stops when the residual's max-norm falls below ``tol`` times the rhs's max-norm.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _column(i, aP, aE, aW, aN, aS, rhs, x, cp, dp):  # pragma: no cover - compiled
    nx, ny = aP.shape
    for j in range(ny):
        d = rhs[i, j]
        if i > 0:
            d += aW[i, j] * x[i - 1, j]
        if i < nx - 1:
            d += aE[i, j] * x[i + 1, j]
        b = aP[i, j]
        if j > 0:
            den = b + aS[i, j] * cp[j - 1]  # sub-diagonal is -aS, super-diagonal is -aN
            cp[j] = -aN[i, j] / den
            dp[j] = (d + aS[i, j] * dp[j - 1]) / den
        else:
            cp[j] = -aN[i, j] / b
            dp[j] = d / b
    x[i, ny - 1] = dp[ny - 1]
    for j in range(ny - 2, -1, -1):
        x[i, j] = dp[j] - cp[j] * x[i, j + 1]


@njit(cache=True)
def _residual_max(aP, aE, aW, aN, aS, rhs, x):  # pragma: no cover - compiled
    nx, ny = aP.shape
    r = 0.0
    for i in range(nx):
        for j in range(ny):
            s = rhs[i, j] - aP[i, j] * x[i, j]
            if i > 0:
                s += aW[i, j] * x[i - 1, j]
            if i < nx - 1:
                s += aE[i, j] * x[i + 1, j]
            if j > 0:
                s += aS[i, j] * x[i, j - 1]
            if j < ny - 1:
                s += aN[i, j] * x[i, j + 1]
            r = max(r, abs(s))
    return r


@njit(cache=True)
def line_gauss_seidel(aP, aE, aW, aN, aS, rhs, x, tol, max_sweeps):  # pragma: no cover
    """Solve in place (``x`` holds the initial guess). Returns (sweeps, relative residual)."""
    nx, ny = aP.shape
    cp = np.empty(ny)
    dp = np.empty(ny)
    scale = 0.0
    for i in range(nx):
        for j in range(ny):
            scale = max(scale, abs(rhs[i, j]))
    if scale == 0.0:
        scale = 1.0
    rel = 0.0
    for sweep in range(max_sweeps):
        if sweep % 2 == 0:
            for i in range(nx):
                _column(i, aP, aE, aW, aN, aS, rhs, x, cp, dp)
        else:
            for i in range(nx - 1, -1, -1):
                _column(i, aP, aE, aW, aN, aS, rhs, x, cp, dp)
        rel = _residual_max(aP, aE, aW, aN, aS, rhs, x) / scale
        if rel < tol:
            return sweep + 1, rel
    return max_sweeps, rel
