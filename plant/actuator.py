"""Actuator disks: rotor cells, the force on the flow, and reported power and thrust (WFSim's).

Rotor ``i`` occupies one x-column of u nodes (the primary node nearest its x) and the primary rows
from the one nearest ``y - D/2`` to the one nearest ``y + D/2``. At each rotor cell
``U_j = sqrt(u² + v²)`` with ``v`` averaged over the two v faces of the row (WFSim's ``vv``).

- force on the flow (N per m depth): ``f_j = -forcescale · ½ρ C'_T U_j² Δy``
- reported power ``P = powerscale · ½ρA C'_T mean_j(U_j³) = κ_P C'_T U_disk³``
- reported thrust ``F = ½ρA C'_T mean_j(U_j²)``, ``A = πD²/4``

``U_disk = (mean_j U_j³)^(1/3)`` (the cube-mean rotor speed) is this project's "rotor-averaged
disk speed": with it the power is exactly ``κ_P C'_T U_disk³``, the QP's power model (DESIGN §4),
so a turbine given ``P*`` produces ``P*`` when its C'_T is not clipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.grid import Grid
from wfdmpc.config.plant import TurbinesConfig, nearest_node, rotor_rows


@dataclass(frozen=True)
class RotorSample:
    """Rotor-cell speeds aggregated per turbine (m/s, (m/s)², (m/s)³), shapes (N,)."""

    mean_U_mps: np.ndarray
    mean_U2: np.ndarray
    mean_U3: np.ndarray
    U_cells_mps: np.ndarray  # (n_cells,)

    @property
    def U_disk_mps(self) -> np.ndarray:
        return np.cbrt(self.mean_U3)


class Rotors:
    """Index maps of all rotor cells (vectorised over turbines)."""

    def __init__(self, grid: Grid, turbines: TurbinesConfig, rho_air_kgm3: float) -> None:
        self.grid = grid
        self.n = turbines.count
        self.rho_air_kgm3 = rho_air_kgm3
        self.forcescale = turbines.forcescale
        area = math.pi * turbines.diameter**2 / 4
        self.kappa_P = turbines.powerscale * 0.5 * rho_air_kgm3 * area  # W/(m/s)^3
        self.kappa_F = 0.5 * rho_air_kgm3 * area  # N/(m/s)^2
        cols, rows, owner = [], [], []
        for k, (x, y) in enumerate(zip(turbines.x, turbines.y, strict=True)):
            col = nearest_node(x, grid.dx_m, grid.Nx)
            r = list(rotor_rows(y, turbines.diameter, grid.dy_m, grid.Ny))
            cols += [col] * len(r)
            rows += r
            owner += [k] * len(r)
        self.col = np.asarray(cols, dtype=np.int64)
        self.row = np.asarray(rows, dtype=np.int64)
        self.owner = np.asarray(owner, dtype=np.int64)
        self.cells_per_rotor = np.bincount(self.owner, minlength=self.n).astype(float)

    def _mean(self, values: np.ndarray) -> np.ndarray:
        return np.bincount(self.owner, weights=values, minlength=self.n) / self.cells_per_rotor

    def sample(self, u: np.ndarray, v: np.ndarray) -> RotorSample:
        uu = u[self.col, self.row]
        vv = 0.5 * (v[self.col, self.row] + v[self.col, self.row + 1])
        U = np.sqrt(uu * uu + vv * vv)
        U2 = U * U
        return RotorSample(self._mean(U), self._mean(U2), self._mean(U2 * U), U)

    def force_field(self, sample: RotorSample, ct: np.ndarray) -> np.ndarray:
        """Force on the flow (N/m), full ``(Nx, Ny)`` array, non-zero on rotor cells only."""
        f = np.zeros((self.grid.Nx, self.grid.Ny))
        cell = -self.forcescale * 0.5 * self.rho_air_kgm3 * ct[self.owner] * sample.U_cells_mps**2
        np.add.at(f, (self.col, self.row), cell * self.grid.dy_m)
        return f

    def power_W(self, sample: RotorSample, ct: np.ndarray) -> np.ndarray:
        return self.kappa_P * ct * sample.mean_U3

    def thrust_N(self, sample: RotorSample, ct: np.ndarray) -> np.ndarray:
        return self.kappa_F * ct * sample.mean_U2


def rated_cap_W(power_W: np.ndarray, rated_power_W: float) -> np.ndarray:
    """Reported (electrical) power with the rated cap; ``rated_power_W = 0`` disables it."""
    return np.minimum(power_W, rated_power_W) if rated_power_W > 0 else power_W.copy()


def ct_from_power(power_setpoint_W: np.ndarray, U_disk_mps: np.ndarray, kappa_P: float,
                  ct_min: float, ct_max: float, rated_power_W: float) -> np.ndarray:
    """Turbine-level conversion ``c = P*/(κ_P U³)``, limited to rated power, then to
    ``[ct_min, ct_max]`` (the actuator's hard range wins over the rated limit)."""
    U3 = np.maximum(U_disk_mps, 1e-6) ** 3
    ct = power_setpoint_W / (kappa_P * U3)
    if rated_power_W > 0:
        ct = np.minimum(ct, rated_power_W / (kappa_P * U3))
    return np.clip(ct, ct_min, ct_max)


def lag_coefficient(h_s: float, tau_s: float) -> float:
    """``a = exp(-h/τ)`` of ``ĉ(k+1) = a ĉ(k) + (1-a) c(k)``; τ = 0 means no lag (a = 0)."""
    return math.exp(-h_s / tau_s) if tau_s > 0 else 0.0
