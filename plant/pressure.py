"""Discrete continuity ``∂u/∂x + 2 ∂v/∂y = 0`` and the exact pressure-correction (projection) solve.

Continuity of pressure cell ``(I, J)`` (WFSim's ``[B1; 2 B2]ᵀ`` rows, signs flipped)::

    Δy (u[I+1,J] - u[I,J]) + 2 Δx (v[I,J+1] - v[I,J]) = 0

with the inflow value in ``u[1, J]``; under zero-gradient outflow and sides the x-flux difference
of the outflow column and the y-flux difference of the two side rows vanish identically, so those
terms are absent (WFSim zeroes the same rows) and the two outflow-corner rows are empty.

Projection: velocities ``w*`` from the momentum predictor are corrected with
``w = w* - G φ / a0`` where ``G`` is the pressure-gradient operator of the momentum equations and
``a0 = ρΔxΔy/Δt*``; continuity ``D w = 0`` then gives ``(D G) φ = a0 · div(w*)``. ``D G`` is the
constant-coefficient operator ``Δy² ∂²/∂x² + 2 Δx² ∂²/∂y²`` with the boundary structure above
(Neumann at the inflow, the outflow column and side rows acting as Dirichlet-type boundaries);
it is factorised once (sparse LU) and every solve is exact, so continuity holds to round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from plant.grid import Grid
from plant.momentum import u_pressure_force, v_pressure_force

# WFSim's partial 3-D correction: continuity is ∂u/∂x + 2 ∂v/∂y = 0 (1 would be plain 2-D).
CONTINUITY_V_FACTOR = 2.0


def divergence(u: np.ndarray, v: np.ndarray, grid: Grid) -> np.ndarray:
    """Continuity residual (m²/s per unit depth) on the p block, shape ``(Nx-2, Ny-2)``."""
    Nx, Ny, dx, dy = grid.Nx, grid.Ny, grid.dx_m, grid.dy_m
    div = np.zeros((Nx - 2, Ny - 2))
    div[:Nx - 3, :] += dy * (u[2:Nx - 1, 1:Ny - 1] - u[1:Nx - 2, 1:Ny - 1])
    div[:, 1:Ny - 3] += CONTINUITY_V_FACTOR * dx * (
        v[1:Nx - 1, 3:Ny - 1] - v[1:Nx - 1, 2:Ny - 2])
    return div


def _index_maps(grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full-array maps to unknown numbers (-1 = not an unknown): pressure, u, v."""
    Nx, Ny = grid.Nx, grid.Ny
    pid = -np.ones((Nx, Ny), dtype=np.int64)
    mask = np.zeros((Nx, Ny), dtype=bool)
    mask[grid.p_block] = True
    for ij in grid.pinned_p:
        mask[ij] = False
    pid[mask] = np.arange(int(mask.sum()))  # row-major over (i, j)
    uid = -np.ones((Nx, Ny), dtype=np.int64)
    uid[grid.u_block] = np.arange(grid.n_u).reshape(Nx - 3, Ny - 2)
    vid = -np.ones((Nx, Ny), dtype=np.int64)
    vid[grid.v_block] = grid.n_u + np.arange(grid.n_v).reshape(Nx - 2, Ny - 3)
    return pid, uid, vid


def _triplets(rows: np.ndarray, cols: np.ndarray, value: float):
    keep = (rows >= 0) & (cols >= 0)
    return rows[keep], cols[keep], np.full(int(keep.sum()), value)


def operators(grid: Grid) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Sparse continuity ``D`` (n_p x (n_u+n_v)) and pressure gradient ``G`` ((n_u+n_v) x n_p)."""
    Nx, Ny, dx, dy = grid.Nx, grid.Ny, grid.dx_m, grid.dy_m
    pid, uid, vid = _index_maps(grid)
    nw, n_p = grid.n_u + grid.n_v, grid.n_p
    parts = []
    # G: u rows get (p_i - p_{i-1}) dy without the outflow column's p, v rows (p_j - p_{j-1}) dx
    # without the side rows' p (WFSim's zeroed B1/B2 columns; see plant.momentum)
    pid_u = pid.copy()
    pid_u[Nx - 2, :] = -1
    pid_v = pid.copy()
    pid_v[:, 1] = -1
    pid_v[:, Ny - 2] = -1
    iu, ju = np.meshgrid(np.arange(2, Nx - 1), np.arange(1, Ny - 1), indexing="ij")
    parts += [_triplets(uid[iu, ju], pid_u[iu, ju], dy),
              _triplets(uid[iu, ju], pid_u[iu - 1, ju], -dy)]
    iv, jv = np.meshgrid(np.arange(1, Nx - 1), np.arange(2, Ny - 1), indexing="ij")
    parts += [_triplets(vid[iv, jv], pid_v[iv, jv], dx),
              _triplets(vid[iv, jv], pid_v[iv, jv - 1], -dx)]
    G = sp.coo_matrix(
        (np.concatenate([q[2] for q in parts]),
         (np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts]))),
        shape=(nw, n_p)).tocsr()
    parts = []
    # D: x part for I = 1..Nx-3 (u[1] is the known inflow), y part for J = 2..Ny-3
    ip, jp = np.meshgrid(np.arange(1, Nx - 2), np.arange(1, Ny - 1), indexing="ij")
    parts += [_triplets(pid[ip, jp], uid[ip + 1, jp], dy), _triplets(pid[ip, jp], uid[ip, jp], -dy)]
    ip, jp = np.meshgrid(np.arange(1, Nx - 1), np.arange(2, Ny - 2), indexing="ij")
    k = CONTINUITY_V_FACTOR * dx
    parts += [_triplets(pid[ip, jp], vid[ip, jp + 1], k), _triplets(pid[ip, jp], vid[ip, jp], -k)]
    D = sp.coo_matrix(
        (np.concatenate([q[2] for q in parts]),
         (np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts]))),
        shape=(n_p, nw)).tocsr()
    return D, G


class Projection:
    """Exact pressure correction for a fixed grid; factorises ``D G`` once."""

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        D, G = operators(grid)
        self._lu = splu((D @ G).tocsc())
        self._pmask = np.zeros((grid.Nx, grid.Ny), dtype=bool)
        self._pmask[grid.p_block] = True
        for ij in grid.pinned_p:
            self._pmask[ij] = False

    def correct(self, u: np.ndarray, v: np.ndarray, p: np.ndarray, a0: float) -> np.ndarray:
        """Make (u, v) satisfy continuity, in place; add the correction to p. Returns φ (Pa)."""
        g = self.grid
        div = divergence(u, v, g)
        inner = self._pmask[g.p_block]
        phi = np.zeros((g.Nx, g.Ny))
        phi[self._pmask] = self._lu.solve(a0 * div[inner])
        u[g.u_block] -= u_pressure_force(phi, g) / a0
        v[g.v_block] -= v_pressure_force(phi, g) / a0
        p += phi
        return phi
