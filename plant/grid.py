"""The staggered grid of the wake solver and the index layout of its unknowns (WFSim's layout).

Primary nodes ``x_I = linspace(0, Lx, Nx)``, ``y_J = linspace(0, Ly, Ny)`` carry the pressure.
Every field is stored as a full ``(Nx, Ny)`` array indexed like WFSim (0-based here):

- ``u[i, j]`` sits on the west face of pressure cell ``i``: ``x = x_i - dx/2``, ``y = y_j``.
  Unknowns ``i = 2..Nx-2``, ``j = 1..Ny-2``; column 1 carries the inflow (column 0 is a dummy copy),
  column ``Nx-1`` and rows 0, ``Ny-1`` are zero-gradient copies.
- ``v[i, j]`` sits on the south face of pressure cell ``j``: ``x = x_i``, ``y = y_j - dy/2``.
  Unknowns ``i = 1..Nx-2``, ``j = 2..Ny-2``; column 0 carries the inflow, rows 0, 1, ``Ny-1`` and
  column ``Nx-1`` are zero-gradient copies.
- ``p[i, j]`` at ``(x_i, y_j)``; unknowns ``i = 1..Nx-2``, ``j = 1..Ny-2`` except the two outflow
  corners ``(Nx-2, 1)`` and ``(Nx-2, Ny-2)``, whose continuity rows are empty under these boundary
  conditions and whose pressure is therefore pinned to 0 (exactly as WFSim removes them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfdmpc.config.plant import MeshConfig


@dataclass(frozen=True)
class Grid:
    """Uniform staggered grid. Lengths in m; arrays are 1-D node coordinates."""

    Nx: int
    Ny: int
    dx_m: float
    dy_m: float
    x_m: np.ndarray  # (Nx,) primary nodes
    y_m: np.ndarray  # (Ny,)

    @classmethod
    def from_mesh(cls, mesh: MeshConfig) -> Grid:
        x = np.linspace(0.0, mesh.Lx, mesh.Nx)
        y = np.linspace(0.0, mesh.Ly, mesh.Ny)
        return cls(mesh.Nx, mesh.Ny, mesh.dx_m, mesh.dy_m, x, y)

    # --- unknown blocks (slices into the full arrays) ---------------------------------------
    @property
    def u_block(self) -> tuple[slice, slice]:
        return slice(2, self.Nx - 1), slice(1, self.Ny - 1)

    @property
    def v_block(self) -> tuple[slice, slice]:
        return slice(1, self.Nx - 1), slice(2, self.Ny - 1)

    @property
    def p_block(self) -> tuple[slice, slice]:
        return slice(1, self.Nx - 1), slice(1, self.Ny - 1)

    @property
    def n_u(self) -> int:
        return (self.Nx - 3) * (self.Ny - 2)

    @property
    def n_v(self) -> int:
        return (self.Nx - 2) * (self.Ny - 3)

    @property
    def n_p(self) -> int:
        return (self.Nx - 2) * (self.Ny - 2) - 2

    @property
    def unknowns(self) -> int:
        """Number of u + v + p unknowns (the size of WFSim's coupled system)."""
        return self.n_u + self.n_v + self.n_p

    @property
    def pinned_p(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """Full-array indices of the two pressure nodes pinned to 0."""
        return (self.Nx - 2, 1), (self.Nx - 2, self.Ny - 2)

    # --- coordinates of each stored index ------------------------------------------------------
    @property
    def x_u(self) -> np.ndarray:
        return self.x_m - self.dx_m / 2

    @property
    def y_u(self) -> np.ndarray:
        return self.y_m.copy()

    @property
    def x_v(self) -> np.ndarray:
        return self.x_m.copy()

    @property
    def y_v(self) -> np.ndarray:
        return self.y_m - self.dy_m / 2

    @property
    def x_lm(self) -> np.ndarray:
        """x at which WFSim evaluates the mixing length of index i: ``x_i + dx/2`` (its ldxx2)."""
        return self.x_m + self.dx_m / 2
