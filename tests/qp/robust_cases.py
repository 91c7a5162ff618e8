"""The robustness grid of the farm QP: the corners of the allowed ranges (weights, references far
above and below the farm's power, near-calm and storm wind speeds, cap on and off), and the
comparison every method must pass on each of them."""

from __future__ import annotations

import itertools

import numpy as np

from wfdmpc.admm.inprocess import InProcessADMM
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.config.control import ControlConfig
from wfdmpc.config.plant import SiteConfig
from wfdmpc.config.reference import MAX_REFERENCE_W
from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus
from wfdmpc.qp.prediction import objective_SI
from wfdmpc.qp.registry import make_solver

REL_TOL = 1e-6
N, M = 9, 10


def _bound(model, name: str, attr: str) -> float:
    return next(getattr(m, attr) for m in model.model_fields[name].metadata
                if getattr(m, attr, None) is not None)


Q_MAX = _bound(ControlConfig, "q", "le")
R_MIN, R_MAX = _bound(ControlConfig, "r", "ge"), _bound(ControlConfig, "r", "le")
W_MAX = _bound(ControlConfig, "w", "le")
U_MAX = _bound(SiteConfig, "u_inf", "le")


def _data(rng: np.random.Generator, U: float, p_ref: str | float, params: QPParameters
          ) -> QPStepData:
    Uv = U * rng.uniform(0.9, 1.0, N)
    c0 = rng.uniform(0.2, 2.0, N)
    prev = np.clip(c0 + rng.uniform(-0.15, 0.15, N), 0.1, 2.0)
    farm_W = float(np.sum(params.kappa_P * Uv**3 * c0))
    value = {"farm": farm_W, "10x": 10 * farm_W, "max": MAX_REFERENCE_W,
             "-max": -MAX_REFERENCE_W, "zero": 0.0}.get(p_ref, p_ref)
    return QPStepData(U_mps=Uv, ct_filtered=c0, ct_prev=prev, p_ref_W=np.full(M, float(value)))


def robustness_grid(seed: int = 3) -> list[tuple[str, QPParameters, QPStepData]]:
    """References × wind speeds at the paper's weights, and every corner of the weight ranges."""
    rng = np.random.default_rng(seed)
    out = []
    for p_ref, U, cap in itertools.product(("-max", "zero", "farm", "10x", "max"),
                                           (0.5, 9.0, U_MAX), (False, True)):
        params = QPParameters(horizon=M, p_rated_W=5e6 if cap else None)
        out.append((f"pref={p_ref}-U={U:g}-cap{int(cap)}", params,
                    _data(rng, U, p_ref, params)))
    for q, r, w, s in itertools.product((0.0, Q_MAX), (R_MIN, R_MAX), (0.0, W_MAX), (0.0, 1.0)):
        params = QPParameters(horizon=M, q=q, r=r, w=w, s=s, p_rated_W=5e6)
        out.append((f"q={q:g}-r={r:g}-w={w:g}-s={s:g}", params,
                    _data(rng, float(rng.choice([0.5, 9.0, U_MAX])), "farm", params)))
    return out


def compare_methods(params: QPParameters, data: QPStepData) -> tuple[bool, str]:
    """Every method optimal, objectives within REL_TOL of each other. The scale is the larger
    of |J*| and the cost of holding the commands, so an optimum of J* = 0 (q = w = 0) is judged
    against a meaningful unit instead of zero."""
    sols = {m: make_solver(m, params, N).solve(data) for m in ("centralized", "cvxpy")}
    # ADMM without the real-time caps of the closed loop (accuracy, not speed, is tested here)
    sols["admm"] = InProcessADMM(params, N, AdmmSettings(
        max_iterations=50000, max_wall_s=60.0, eps_rel=1e-9, eps_abs=1e-11)).solve(data)
    status = {m: s.status.value for m, s in sols.items()}
    if any(s.status is not SolveStatus.OPTIMAL for s in sols.values()):
        return False, f"status {status}"
    objectives = np.array([s.objective for s in sols.values()])
    hold = np.repeat(np.clip(data.ct_prev, params.ct_min, params.ct_max)[:, None], M, axis=1)
    scale = max(float(np.min(np.abs(objectives))), objective_SI(params, data, hold), 1e-300)
    spread = float(np.ptp(objectives)) / scale
    return spread <= REL_TOL, f"relative spread {spread:.3g} (J {objectives})"
