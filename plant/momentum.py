"""Finite-volume momentum coefficients of the u and v equations (WFSim's discretisation).

Per unit depth, backward Euler with time-term step ``dt_star``, first-order upwind convection
with face fluxes from the previous iterate (Picard), mixing-length stress, no molecular viscosity::

    aP u_P - Σ a_nb u_nb = a_t u_P^n - Δp·Δy + S_x,       a_t = ρ Δx Δy / dt_star

with ``a_nb = max(∓F_face, 0)`` and ``aP = Σ a_nb + (F_e - F_w + F_n - F_s) + T_n + T_s + a_t``.
The mixing-length stress ``∂/∂y(ρ l_m² |∂u/∂y| ∂u/∂y)`` enters as
``T_n = ρ l_m² Δx/Δy² |u_N - u_P|`` (and ``T_s`` likewise) with ``l_m`` taken at the node, for
both faces, as WFSim does (see :func:`u_system` and :func:`v_system` for the two places where
WFSim's stencil is not mirror-symmetric in y). The v equation is the mirror image with
``∂/∂x(ρ l_m² |∂v/∂x| ∂v/∂x)``.

Boundaries (folded into the coefficients, as WFSim's ``BoundaryConditions``): inflow Dirichlet
through the west link of the first unknown column; zero gradient at the outflow and both sides
(``aP -= a_nb`` and the link dropped). The pressure gradient leaves out the outflow column (for
u) and the side rows (for v), i.e. ``p = 0`` there, as WFSim's B1/B2 do. All arrays are the
unknown blocks of :mod:`plant.grid`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant.grid import Grid


@dataclass
class MomentumSystem:
    """Coefficients on an unknown block (shape ``(nx, ny)``); ``rhs0`` excludes the pressure."""

    aP: np.ndarray
    aE: np.ndarray
    aW: np.ndarray
    aN: np.ndarray
    aS: np.ndarray
    rhs0: np.ndarray


def _upwind(Fe: np.ndarray, Fw: np.ndarray, Fn: np.ndarray, Fs: np.ndarray):
    aE = np.maximum(-Fe, 0.0)
    aW = np.maximum(Fw, 0.0)
    aN = np.maximum(-Fn, 0.0)
    aS = np.maximum(Fs, 0.0)
    aP = aE + aW + aN + aS + (Fe - Fw + Fn - Fs)
    return aP, aE, aW, aN, aS


def _fold_boundaries(s: MomentumSystem, west_value: np.ndarray) -> MomentumSystem:
    """Zero-gradient east/north/south, Dirichlet west (``west_value`` along the first column)."""
    s.aP[-1, :] -= s.aE[-1, :]
    s.aE[-1, :] = 0.0
    s.aP[:, -1] -= s.aN[:, -1]
    s.aN[:, -1] = 0.0
    s.aP[:, 0] -= s.aS[:, 0]
    s.aS[:, 0] = 0.0
    s.rhs0[0, :] += s.aW[0, :] * west_value
    s.aW[0, :] = 0.0
    return s


def u_system(u: np.ndarray, v: np.ndarray, u_old: np.ndarray, lm_m: np.ndarray, grid: Grid,
             rho: float, dt_star_s: float, force_u_N: np.ndarray,
             stencil: str = "symmetric") -> MomentumSystem:
    """u-momentum on the u block. ``force_u_N``: actuator force per unit depth (N/m), block
    shaped, positive along +x (a rotor's thrust on the flow is negative).

    ``stencil="wfsim"`` takes the south face's ``|∂u/∂y|`` from the u node one step downstream
    (i+1), as WFSim's ``Turbulence.m`` does; ``"symmetric"`` uses the node's own south face,
    which keeps the discretisation mirror-symmetric in y."""
    Nx, Ny, dx, dy = grid.Nx, grid.Ny, grid.dx_m, grid.dy_m
    I, J = grid.u_block
    uP = u[I, J]
    Fe = 0.5 * rho * dy * (u[3:Nx, J] + uP)
    Fw = 0.5 * rho * dy * (uP + u[1:Nx - 2, J])
    Fn = 0.5 * rho * dx * (v[I, 2:Ny] + v[1:Nx - 2, 2:Ny])
    Fs = 0.5 * rho * dx * (v[I, J] + v[1:Nx - 2, J])
    aP, aE, aW, aN, aS = _upwind(Fe, Fw, Fn, Fs)
    c = rho * lm_m[I, J] ** 2 * dx / dy**2
    Tn = c * np.abs(u[I, 2:Ny] - uP)
    if stencil == "wfsim":
        Ts = c * np.abs(u[3:Nx, 0:Ny - 2] - u[3:Nx, J])
    elif stencil == "symmetric":
        Ts = c * np.abs(u[I, 0:Ny - 2] - uP)
    else:
        raise ValueError(f"stencil must be 'symmetric' or 'wfsim', got {stencil!r}")
    aN += Tn
    aS += Ts
    a_t = rho * dx * dy / dt_star_s
    aP += Tn + Ts + a_t
    rhs0 = a_t * u_old[I, J] + force_u_N
    return _fold_boundaries(MomentumSystem(aP, aE, aW, aN, aS, rhs0), u[1, J])


def v_system(u: np.ndarray, v: np.ndarray, v_old: np.ndarray, lm_m: np.ndarray, grid: Grid,
             rho: float, dt_star_s: float, stencil: str = "symmetric") -> MomentumSystem:
    """v-momentum on the v block (no lateral rotor force: no yaw).

    ``stencil="wfsim"`` uses the mixing length of the u row with the same index (y_j), as WFSim
    does; ``"symmetric"`` interpolates it to the v row (y_j - dy/2), which keeps mirror symmetry."""
    Nx, Ny, dx, dy = grid.Nx, grid.Ny, grid.dx_m, grid.dy_m
    I, J = grid.v_block
    vP = v[I, J]
    Fe = 0.5 * rho * dy * (u[2:Nx, J] + u[2:Nx, 1:Ny - 2])
    Fw = 0.5 * rho * dy * (u[I, J] + u[I, 1:Ny - 2])
    Fn = 0.5 * rho * dx * (vP + v[I, 3:Ny])
    Fs = 0.5 * rho * dx * (v[I, 1:Ny - 2] + vP)
    aP, aE, aW, aN, aS = _upwind(Fe, Fw, Fn, Fs)
    if stencil == "wfsim":
        lm_v = lm_m[I, J]
    elif stencil == "symmetric":
        lm_v = 0.5 * (lm_m[I, J] + lm_m[I, 1:Ny - 2])
    else:
        raise ValueError(f"stencil must be 'symmetric' or 'wfsim', got {stencil!r}")
    c = rho * lm_v**2 * dy / dx**2
    Te = c * np.abs(v[2:Nx, J] - vP)
    Tw = c * np.abs(v[0:Nx - 2, J] - vP)
    aE += Te
    aW += Tw
    a_t = rho * dx * dy / dt_star_s
    aP += Te + Tw + a_t
    rhs0 = a_t * v_old[I, J]
    return _fold_boundaries(MomentumSystem(aP, aE, aW, aN, aS, rhs0), v[0, J])


def u_pressure_force(p: np.ndarray, grid: Grid) -> np.ndarray:
    """``(p_i - p_{i-1}) Δy`` on the u block (N/m): subtract it from the u rhs.

    The outflow column's pressure is left out (taken as 0), exactly as WFSim zeroes those
    columns of its gradient matrix B1: this is how its u-momentum sees ``p = 0`` at the outflow.
    """
    I, J = grid.u_block
    Nx = grid.Nx
    dp = p[I, J] - p[1:Nx - 2, J]
    dp[-1, :] = -p[Nx - 3, J]
    return dp * grid.dy_m


def v_pressure_force(p: np.ndarray, grid: Grid) -> np.ndarray:
    """``(p_j - p_{j-1}) Δx`` on the v block (N/m): subtract it from the v rhs.

    The two side rows' pressures are left out (taken as 0), as WFSim zeroes those columns of B2.
    """
    I, J = grid.v_block
    Ny = grid.Ny
    dp = p[I, J] - p[I, 1:Ny - 2]
    dp[:, 0] = p[I, 2]
    dp[:, -1] = -p[I, Ny - 3]
    return dp * grid.dx_m
