"""Scenario section ``[distributed.admm]``: how ADMM iterates, when it stops (docs/design.md §5).

This section is the one definition (and the one validator) of the ADMM settings:
:class:`wfdmpc.admm.settings.AdmmSettings` is this model. All penalties are in solver units
(ĉ, MN). ρ_i follows each turbine's curvature, which moves with U: it changes only at a step
boundary, where the agent rescales its scaled duals, so the map that Anderson accelerates stays
fixed within a step; there is no within-step residual balancing. admm_rho_factor = 0.3: replaying
the exact QP steps of real runs in-process (warm-started in sequence, tolerances scaled by
√(64/N)), factor 0.2 → 0.3 took the median iterations from 22 to 20 (paper-9ms, N = 64, 100
steps), from 29 to 25 (paper-12ms) and from 29 to 27 (paper256-9ms, 40 steps); 0.25 and 0.35
took 21 on paper-9ms, 0.4 took 23, 0.1 took 27. The largest distance from the centralized C'_T
was 5.6e-5, 6.6e-5 and 3.5e-4 (0.2: 9.7e-5, 4.4e-5, 1.3e-4). On synthetic closed-loop sequences
(N = 64, 20 steps each, w 0/1e3/1e4 × s 0/0.5/1, with and without the rated cap) 0.3 took as
many or fewer iterations than 0.2 in all 18 cases, never farther than 4.9e-4 (0.2: 4.1e-4).
(An earlier replay, before the tolerances were scaled: factor 1 took 36 iterations at N = 64
and stopped 3.8e-3 from the optimum at N = 256.)
"""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from wfdmpc.config.base import Section, field


class AdmmConfig(Section):
    """ADMM among the turbine agents: stopping rule, caps, penalties ρ, over-relaxation and
    Anderson acceleration (the one definition of the ADMM settings)."""

    eps_abs: float = field(1e-7, doc="absolute residual tolerance of Boyd et al. (2011) §3.3 "
                           "(solver units; beyond 64 agents both tolerances tighten by "
                           "(64/N)^0.6, wfdmpc.admm.coordinator.tolerance_scale)", ge=0.0, le=1.0)
    eps_rel: float = field(1e-5, doc="relative residual tolerance (eps_abs and eps_rel not both "
                           "0)", ge=0.0, le=1.0)
    max_iterations: int = field(300, doc="iteration cap per control step", ge=1, le=100000)
    max_wall_s: float = field(0.8, doc="wall-time cap per control step (inside the period, so "
                              "the loop never misses it)", unit="s", gt=0.0, le=3600.0)
    admm_rho0: float = field(
        0.0, doc="power-coupling penalty ρ in (ĉ units)⁻²; 0: from each turbine's local "
        "curvature (wfdmpc.admm.local_qp.own_rhos) times admm_rho_factor", ge=0.0, le=1e12)
    admm_rho_factor: float = field(0.3, doc="multiplier on the curvature-based ρ when admm_rho0 "
                                   "is 0 (0.3: fewest iterations on real runs, see module doc)",
                                   gt=0.0, le=1e6)
    admm_rho_m_factor: float = field(1.0, doc="mean-force penalty ρ_m as a multiple of 2 w_e "
                                     "(unused at w_e = 0)", gt=0.0, le=1e6)
    over_relaxation: float = field(1.0, doc="relaxation α of the Douglas–Rachford/ADMM step",
                                   gt=0.0, lt=2.0)
    acceleration: Literal["anderson", "none"] = field(
        "anderson", doc="'anderson' (type-II Anderson on the ADMM fixed-point map, distributed "
        "through inner products) or 'none'")
    anderson_memory: int = field(10, doc="stored differences of the Anderson acceleration",
                                 ge=1, le=20)
    anderson_regularization: float = field(1e-10, doc="Tikhonov weight of the Anderson mixing "
                                           "least squares, relative to the Gram matrix's scale",
                                           ge=0.0, le=1.0)
    safeguard: float = field(10.0, doc="an accelerated residual above safeguard × the step's "
                             "best residual restarts the acceleration from a plain step",
                             gt=1.0, le=1e6)
    warm_start: bool = field(True, doc="start each step from the previous step's time-shifted "
                             "state")
    local_solver: Literal["auto", "daqp", "clarabel"] = field(
        "auto", doc="the agents' exact local QP backend: 'auto' (DAQP when installed, else "
        "Clarabel), 'daqp' or 'clarabel'")

    @model_validator(mode="after")
    def _tolerance_given(self) -> AdmmConfig:
        if self.eps_abs == 0.0 and self.eps_rel == 0.0:
            raise ValueError("eps_abs and eps_rel are both 0: ADMM would never stop on its "
                             "residuals; give at least one > 0")
        return self
