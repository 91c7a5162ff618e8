"""One time step of the 2-D wake flow: WFSim's discrete equations, solved by projection.

WFSim (Boersma et al. 2018) assembles, once per step (one Picard linearisation, coefficients and
rotor forces from the previous field), the coupled saddle-point system in (u, v, p) and solves it
with a sparse direct solver. Here the same linearised momentum equations (:mod:`plant.momentum`)
and the same continuity equations (:mod:`plant.pressure`) are solved by an incremental
pressure-correction step instead:

1. momentum predictor with the old pressure gradient, each component by line Gauss–Seidel
   (:mod:`plant.linesolve`) to a tight relative residual;
2. exact pressure-correction solve of the constant-coefficient operator ``D G`` (factorised once);
3. velocity correction ``w = w* - G φ / a0`` and ``p += φ``, ``a0 = ρΔxΔy/Δt*``.

Repeating 1–3 with fixed coefficients (``outer_iterations > 1``) converges to WFSim's coupled
solution of the step. With one pass (the default) continuity holds to round-off after every step
and any steady state satisfies exactly WFSim's discrete momentum and continuity equations; the
transient differs from the coupled solve by the splitting error ``(A - a0)·Gφ/a0``, which is
largest when the pressure jumps (the first seconds after a uniform start).
Why: WFSim's sparse LU of the coupled system takes ~0.8 s per step under Octave on the
64-turbine mesh (~60 000 unknowns); this step takes ~6 ms (``wfdmpc bench plant``). With
``[plant.numerics]`` set to WFSim's stencil and first-step relaxation, the 9-turbine reference
is reproduced within 0.1 % per turbine over 300 s, so the splitting error is negligible there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant.grid import Grid
from plant.linesolve import line_gauss_seidel
from plant.momentum import u_pressure_force, u_system, v_pressure_force, v_system
from plant.pressure import Projection


def apply_zero_gradient(u: np.ndarray, v: np.ndarray) -> None:
    """Ghost values (WFSim's ``Updateboundaries``): sides and outflow copy the interior."""
    u[:, 0] = u[:, 1]
    u[:, -1] = u[:, -2]
    u[-1, :] = u[-2, :]
    v[:, 1] = v[:, 2]
    v[:, 0] = v[:, 1]
    v[:, -1] = v[:, -2]
    v[-1, :] = v[-2, :]


@dataclass(frozen=True)
class StepStats:
    sweeps_u: int
    sweeps_v: int
    residual_u: float  # relative max-norm residual of the last momentum solve
    residual_v: float


class FlowSolver:
    """State (u, v, p) on a :class:`Grid` (full arrays, m/s and Pa) and its time step."""

    def __init__(self, grid: Grid, *, rho_air_kgm3: float, dt_star_s: float, lm_m: np.ndarray,
                 u_init_mps: float, v_init_mps: float, outer_iterations: int = 1,
                 stencil: str = "symmetric", momentum_tol: float = 1e-9,
                 max_sweeps: int = 30) -> None:
        if outer_iterations < 1:
            raise ValueError(f"outer_iterations must be ≥ 1, got {outer_iterations}")
        self.grid = grid
        self.rho_air_kgm3 = rho_air_kgm3
        self.dt_star_s = dt_star_s
        self.lm_m = lm_m
        self.outer_iterations = outer_iterations
        self.stencil = stencil
        self.momentum_tol = momentum_tol
        self.max_sweeps = max_sweeps
        self.a0 = rho_air_kgm3 * grid.dx_m * grid.dy_m / dt_star_s
        self.projection = Projection(grid)
        shape = (grid.Nx, grid.Ny)
        self.u = np.full(shape, float(u_init_mps))
        self.v = np.full(shape, float(v_init_mps))
        self.p = np.zeros(shape)

    def _solve(self, system, pressure: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, int, float]:
        x = np.ascontiguousarray(x0)
        rhs = system.rhs0 - pressure
        sweeps, res = line_gauss_seidel(system.aP, system.aE, system.aW, system.aN, system.aS,
                                        rhs, x, self.momentum_tol, self.max_sweeps)
        return x, int(sweeps), float(res)

    def step(self, force_u_N: np.ndarray, u_inflow_mps: np.ndarray, v_inflow_mps: float,
             relaxation: float = 1.0) -> StepStats:
        """Advance one step. ``force_u_N``: (Nx, Ny) force per unit depth on u nodes (N/m);
        ``u_inflow_mps``: (Ny,) inflow u at the new time; ``v_inflow_mps``: inflow v.

        ``relaxation`` α < 1 keeps ``(1-α)`` of the old state (WFSim does this with α = 0.1 in its
        very first step); a blend of two divergence-free fields stays divergence-free."""
        if not 0.0 < relaxation <= 1.0:
            raise ValueError(f"relaxation must be in (0, 1], got {relaxation}")
        g, u, v, p = self.grid, self.u, self.v, self.p
        u[0, :] = u_inflow_mps
        u[1, :] = u_inflow_mps
        v[0, :] = v_inflow_mps
        apply_zero_gradient(u, v)
        old = (u.copy(), v.copy(), p.copy()) if relaxation < 1.0 else None
        su = u_system(u, v, u, self.lm_m, g, self.rho_air_kgm3, self.dt_star_s,
                      force_u_N[g.u_block], self.stencil)
        sv = v_system(u, v, v, self.lm_m, g, self.rho_air_kgm3, self.dt_star_s, self.stencil)
        stats = None
        for _ in range(self.outer_iterations):
            xu, nu, ru = self._solve(su, u_pressure_force(p, g), u[g.u_block])
            xv, nv, rv = self._solve(sv, v_pressure_force(p, g), v[g.v_block])
            u[g.u_block] = xu
            v[g.v_block] = xv
            self.projection.correct(u, v, p, self.a0)
            stats = StepStats(nu, nv, ru, rv)
        if old is not None:
            for new, prev in zip((u, v, p), old, strict=True):
                new *= relaxation
                new += (1.0 - relaxation) * prev
        apply_zero_gradient(u, v)
        assert stats is not None
        return stats
