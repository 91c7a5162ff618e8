"""Solver units for the farm QP: MW and MN, cost divided by 1e12 (DESIGN §4).

With SI weights (q per W², w per N², r = 1e12 per C'_T²) the QP's data span 24 orders of
magnitude and interior-point solvers return wrong answers. In MW/MN the same problem has weights
q, w s, w (1−s) 1e-2 and r / 1e12, all O(1) for the paper's values. Every solver scales here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData

UNIT_W = 1e6  # solver power unit: 1 MW
UNIT_N = 1e6  # solver force unit: 1 MN
COST_SCALE = UNIT_W**2  # J_SI = COST_SCALE * J_scaled (power and force units share the factor)

# Clarabel stops when the duality gap is below tol_gap_abs OR tol_gap_rel·|J|. The unavoidable
# tracking error makes J large (~1e3 scaled) while the flattest direction (last commands, curvature
# ~ r) is O(1), so c is only accurate to ~sqrt(gap / r): the default 1e-8 gives c errors ~1e-4.
# 1e-12 gives ~3e-6 (measured on the 64-turbine benchmark) for one or two more iterations.
CLARABEL_TOLERANCES: dict[str, float] = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12}


@dataclass(frozen=True)
class ScaledWeights:
    """The cost weights in solver units (per MW², per MN², per C'_T²)."""

    q: float
    w_dynamic: float
    w_equalise: float
    r: float

    @classmethod
    def of(cls, params: QPParameters) -> ScaledWeights:
        force_factor = UNIT_N**2 / COST_SCALE
        return cls(q=params.q * UNIT_W**2 / COST_SCALE,
                   w_dynamic=params.w_dynamic * force_factor,
                   w_equalise=params.w_equalise * force_factor,
                   r=params.r / COST_SCALE)


@dataclass(frozen=True)
class ScaledStep:
    """One step's data in solver units; per-turbine arrays have shape (N,), p_ref_MW (M,)."""

    power_gain_MW: np.ndarray  # κ_P U_i³: MW per unit C'_T
    thrust_gain_MN: np.ndarray  # κ_F U_i²: MN per unit C'_T
    ct_filtered: np.ndarray
    ct_prev: np.ndarray
    p_ref_MW: np.ndarray

    @classmethod
    def of(cls, params: QPParameters, data: QPStepData) -> ScaledStep:
        return cls(power_gain_MW=params.kappa_P * data.U_mps**3 / UNIT_W,
                   thrust_gain_MN=params.kappa_F * data.U_mps**2 / UNIT_N,
                   ct_filtered=data.ct_filtered, ct_prev=data.ct_prev,
                   p_ref_MW=data.p_ref_W / UNIT_W)


def p_rated_MW(params: QPParameters) -> float | None:
    """The rated-power cap in MW, or None without a cap."""
    return None if params.p_rated_W is None else params.p_rated_W / UNIT_W


def check_step(params: QPParameters, data: QPStepData, n_turbines: int) -> None:
    """Refuse data that does not fit a solver built for ``n_turbines`` and ``params``."""
    if data.turbines != n_turbines:
        raise ValueError(f"U has {data.turbines} turbines, the solver was built for {n_turbines}")
    if data.p_ref_W.size != params.horizon:
        raise ValueError(f"p_ref_W has {data.p_ref_W.size} entries, expected M = {params.horizon}")
