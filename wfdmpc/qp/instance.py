"""The farm QP's data (DESIGN §4): parameters fixed for a run, and the data of one time step.

Shapes: N turbines, horizon M. Units are SI (W, N, m/s); solvers scale internally.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class QPParameters:
    """What stays fixed over a run: model constants, bounds and weights (SI units)."""

    h_s: float = 1.0
    tau_s: float = 5.0
    horizon: int = 10
    rho_air_kgm3: float = 1.2
    diameter_m: float = 126.4
    powerscale: float = 0.99
    ct_min: float = 0.1
    ct_max: float = 2.0
    dct_max: float = 0.2
    p_rated_W: float | None = None  # None: no rated-power constraint
    q: float = 1.0  # per W^2
    r: float = 1e12  # per (C'_T)^2
    w: float = 1e3  # per N^2
    s: float = 0.5

    def __post_init__(self) -> None:
        checks = [
            ("h", self.h_s > 0, "> 0 s"), ("tau", self.tau_s >= 0, "≥ 0 s"),
            ("M", isinstance(self.horizon, int) and self.horizon >= 1, "an integer ≥ 1"),
            ("rho_air_kgm3", self.rho_air_kgm3 > 0, "> 0 kg/m^3"),
            ("diameter", self.diameter_m > 0, "> 0 m"),
            ("powerscale", self.powerscale > 0, "> 0"),
            ("ct_min", self.ct_min >= 0, "≥ 0"),
            ("ct_max", self.ct_max > self.ct_min, f"> ct_min = {self.ct_min}"),
            ("dct_max", self.dct_max > 0, "> 0"),
            ("p_rated_W", self.p_rated_W is None or self.p_rated_W > 0, "> 0 W or null"),
            ("q", self.q >= 0, "≥ 0"), ("r", self.r > 0, "> 0 (it makes the QP strictly convex)"),
            ("w", self.w >= 0, "≥ 0"), ("s", 0 <= self.s <= 1, "in [0, 1]"),
        ]
        for name, ok, allowed in checks:
            value = getattr(self, _FIELD_OF_KEY.get(name, name))
            if not ok or (isinstance(value, float) and not math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} is out of range (allowed: {allowed})")

    @property
    def area_m2(self) -> float:
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def lag_a(self) -> float:
        """Discrete lag pole a = exp(-h/tau) of the C'_T filter (0 when tau = 0)."""
        return math.exp(-self.h_s / self.tau_s) if self.tau_s > 0 else 0.0

    @property
    def kappa_P(self) -> float:
        """P = kappa_P U^3 C'_T, in W per (m/s)^3."""
        return self.powerscale * 0.5 * self.rho_air_kgm3 * self.area_m2

    @property
    def kappa_F(self) -> float:
        """F = kappa_F U^2 C'_T, in N per (m/s)^2."""
        return 0.5 * self.rho_air_kgm3 * self.area_m2

    @property
    def w_dynamic(self) -> float:
        """Weight of the thrust change term, w s."""
        return self.w * self.s

    @property
    def w_equalise(self) -> float:
        """Weight of the spread around the mean thrust, w (1 - s) 1e-2."""
        return self.w * (1.0 - self.s) * 1e-2


_FIELD_OF_KEY = {"h": "h_s", "tau": "tau_s", "M": "horizon", "diameter": "diameter_m"}


@dataclass(frozen=True)
class QPStepData:
    """Data of one step t0: per-turbine arrays of shape (N,), the reference of shape (M,)."""

    U_mps: np.ndarray  # rotor-disk wind speed, held over the horizon
    ct_filtered: np.ndarray  # ĉ_i(0), filtered (applied) C'_T now
    ct_prev: np.ndarray  # c_i(-1), last command
    p_ref_W: np.ndarray  # P_ref(k), k = 1..M

    def __post_init__(self) -> None:
        n = np.asarray(self.U_mps).shape
        for name in ("U_mps", "ct_filtered", "ct_prev", "p_ref_W"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"{name} must be a 1-D list, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} has non-finite values")
            object.__setattr__(self, name, arr)
        for name in ("ct_filtered", "ct_prev"):
            if getattr(self, name).shape != n:
                raise ValueError(f"{name} has {getattr(self, name).size} entries, U has {n[0]}")
        if np.any(self.U_mps < 0):
            raise ValueError("U must be ≥ 0 m/s")

    @property
    def turbines(self) -> int:
        return int(self.U_mps.size)


class SolveStatus(enum.Enum):
    """One status vocabulary for every QP/ADMM solver."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    INFEASIBLE = "infeasible"
    ERROR = "error"

    @property
    def usable(self) -> bool:
        """A solution that may be applied (inaccurate or capped iterates are still feasible)."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.OPTIMAL_INACCURATE,
                        SolveStatus.MAX_ITERATIONS, SolveStatus.TIME_LIMIT)


@dataclass
class QPSolution:
    """Commands c_i(k), shape (N, M), the objective J in SI units, and solver stats."""

    ct: np.ndarray
    objective: float
    status: SolveStatus
    solve_s: float
    iterations: int = 0
    info: dict = field(default_factory=dict)
