"""WFSim's mixing-length field: a ramp behind every rotor, summed, smoothed by a 3x3 disk kernel.

``l_m = lm_slope * (x' - d_lower)`` for ``d_lower < x' < d_upper`` and ``-D/2 < y' <= D/2`` in
turbine coordinates (x' along the mean inflow direction), zero elsewhere; summed over turbines,
then averaged once with the radius-1 disk kernel (zero outside the domain). As in WFSim
(``ConstructLmu(ldxx2, ldyy, ...)``) the field of index ``(i, j)`` is evaluated at
``(x_i + dx/2, y_j)`` and used for both momentum equations at that index.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import correlate

from plant.grid import Grid


def disk_kernel_3x3() -> np.ndarray:
    """MATLAB's ``fspecial('disk', 1)``: each pixel's area inside the unit disk, normalised.

    The centre pixel lies fully inside; an edge pixel [0.5, 1.5] x [-0.5, 0.5] holds
    ``a = ∫_{-1/2}^{1/2} (sqrt(1-t²) - 1/2) dt``; the four corners share the rest of the disk's
    area π, so the kernel sums to one after dividing by π.
    """
    def prim(t: float) -> float:  # antiderivative of sqrt(1 - t²)
        return 0.5 * (t * math.sqrt(1.0 - t * t) + math.asin(t))

    edge = 2.0 * prim(0.5) - 0.5
    corner = (math.pi - 1.0 - 4.0 * edge) / 4.0
    k = np.array([[corner, edge, corner], [edge, 1.0, edge], [corner, edge, corner]])
    return k / k.sum()


def mixing_length_m(grid: Grid, turbine_x_m: np.ndarray, turbine_y_m: np.ndarray,
                    diameter_m: float, d_lower_m: float, d_upper_m: float, lm_slope: float,
                    wind_dir_rad: float = 0.0) -> np.ndarray:
    """Mixing-length field (m), shape ``(Nx, Ny)``, indexed like the velocity arrays."""
    X, Y = np.meshgrid(grid.x_lm, grid.y_m, indexing="ij")
    c, s = math.cos(wind_dir_rad), math.sin(wind_dir_rad)
    lm = np.zeros_like(X)
    for xt, yt in zip(turbine_x_m, turbine_y_m, strict=True):
        dxt, dyt = X - xt, Y - yt
        xw = c * dxt + s * dyt  # along the wind
        yw = -s * dxt + c * dyt
        inside = (xw > d_lower_m) & (xw < d_upper_m) & (yw <= diameter_m / 2) & (
            yw > -diameter_m / 2)
        lm[inside] += lm_slope * (xw[inside] - d_lower_m)
    return correlate(lm, disk_kernel_3x3(), mode="constant", cval=0.0)
