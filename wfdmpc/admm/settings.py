"""Settings of the distributed ADMM solver (DESIGN §5): tolerances, caps, ρ and acceleration."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class AdmmSettings:
    """How ADMM iterates and when it stops. All penalties are in solver units (ĉ, MN).

    eps_abs, eps_rel: absolute / relative tolerances of Boyd et al. (2011) §3.3, ≥ 0 and not both
        0 (defaults 1e-7 / 1e-5).
    max_iterations: hard cap per step, an integer ≥ 1 (default 300).
    max_wall_s: wall-time cap per step in seconds, > 0 (default 0.8: inside a 1 s period);
        ``math.inf``: no cap (simulation: iterate to the tolerance).
    rho0: power-coupling penalty in (ĉ units)⁻²; None (default) picks it from the local
        curvature (see ``wfdmpc.admm.local_qp.curvature_rho``); otherwise > 0.
    rho_factor: multiplier on the curvature-based ρ when rho0 is None, > 0 (default 1).
    rho_m_factor: mean-force penalty ρ_m as a multiple of 2 w_e, > 0 (default 1); unused at
        w_e = 0.
    (ρ_i follows each turbine's curvature, which moves with U: it changes only at a step
    boundary, where the agent rescales its scaled duals, so the map that Anderson accelerates
    stays fixed within a step. A sweep at N = 64 showed rho_factor in [0.3, 1] within ±15% of the
    best iteration count at w = 1e3 and w = 0; there is no within-step residual balancing.)
    over_relaxation: relaxation α of the Douglas–Rachford/ADMM step, in (0, 2) (default 1.0).
    acceleration: "anderson" (type-II Anderson on the ADMM fixed-point map, distributed through
        inner products) or "none".
    anderson_memory: number of stored differences, an integer in [1, 20] (default 10).
    anderson_regularization: Tikhonov weight of the mixing least squares, ≥ 0 (default 1e-10,
        relative to the Gram matrix's scale).
    safeguard: an accelerated residual larger than safeguard × the best residual of the step
        restarts the acceleration from a plain step, > 1 (default 10).
    warm_start: start each step from the previous step's time-shifted state.
    local_solver: the agents' exact QP backend, "auto" (DAQP when installed, else Clarabel),
        "daqp" or "clarabel".
    """

    eps_abs: float = 1e-7
    eps_rel: float = 1e-5
    max_iterations: int = 300
    max_wall_s: float = 0.8
    rho0: float | None = None
    rho_factor: float = 1.0
    rho_m_factor: float = 1.0
    over_relaxation: float = 1.0
    acceleration: Literal["anderson", "none"] = "anderson"
    anderson_memory: int = 10
    anderson_regularization: float = 1e-10
    safeguard: float = 10.0
    warm_start: bool = True
    local_solver: Literal["auto", "daqp", "clarabel"] = "auto"

    def __post_init__(self) -> None:
        checks = [
            ("eps_abs", self.eps_abs >= 0, "≥ 0"),
            ("eps_rel", self.eps_rel >= 0 and (self.eps_rel > 0 or self.eps_abs > 0),
             "≥ 0, and eps_abs, eps_rel not both 0"),
            ("max_iterations", isinstance(self.max_iterations, int) and self.max_iterations >= 1,
             "an integer ≥ 1"),
            ("max_wall_s", self.max_wall_s > 0, "> 0 s"),
            ("rho0", self.rho0 is None or self.rho0 > 0, "> 0 or None"),
            ("rho_factor", self.rho_factor > 0, "> 0"),
            ("rho_m_factor", self.rho_m_factor > 0, "> 0"),
            ("over_relaxation", 0 < self.over_relaxation < 2, "in (0, 2)"),
            ("acceleration", self.acceleration in ("anderson", "none"), "'anderson' or 'none'"),
            ("anderson_memory", isinstance(self.anderson_memory, int)
             and 1 <= self.anderson_memory <= 20, "an integer in [1, 20]"),
            ("anderson_regularization", self.anderson_regularization >= 0, "≥ 0"),
            ("safeguard", self.safeguard > 1, "> 1"),
            ("local_solver", self.local_solver in ("auto", "daqp", "clarabel"),
             "'auto', 'daqp' or 'clarabel'"),
        ]
        for name, ok, allowed in checks:
            value = getattr(self, name)
            bad_float = isinstance(value, float) and not math.isfinite(value) and not (
                name == "max_wall_s" and value == math.inf)
            if not ok or bad_float:
                raise ValueError(f"AdmmSettings.{name} = {value!r} is out of range "
                                 f"(allowed: {allowed})")
