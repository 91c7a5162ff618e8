"""An independent centralized reference of the farm QP for the ADMM tests.

Plain cvxpy with explicit filter-state variables ĉ(k), k = 0..M, and the mean thrust written
inline, in MW/MN (cost / 1e12); nothing from wfdmpc's own model code is reused.
"""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData


def reference_solve(p: QPParameters, d: QPStepData) -> tuple[np.ndarray, float]:
    """Return the optimal commands (N, M) and J in SI units."""
    N, M = d.U_mps.size, p.horizon
    area = math.pi * p.diameter_m**2 / 4
    a = math.exp(-p.h_s / p.tau_s) if p.tau_s > 0 else 0.0
    kP = p.powerscale * 0.5 * p.rho_air_kgm3 * area * d.U_mps**3 / 1e6  # MW per unit C'_T
    kF = 0.5 * p.rho_air_kgm3 * area * d.U_mps**2 / 1e6  # MN per unit C'_T
    c = cp.Variable((N, M))
    chat = cp.Variable((N, M + 1))
    cons = [chat[:, 0] == d.ct_filtered,
            chat[:, 1:] == a * chat[:, :-1] + (1 - a) * c,
            c >= p.ct_min, c <= p.ct_max]
    c_full = cp.hstack([d.ct_prev.reshape(-1, 1), c])
    cons += [cp.abs(c_full[:, 1:] - c_full[:, :-1]) <= p.dct_max]
    P = cp.multiply(kP.reshape(-1, 1), chat)
    F = cp.multiply(kF.reshape(-1, 1), chat)
    if p.p_rated_W is not None:
        cons.append(P[:, 1:] <= p.p_rated_W / 1e6)
    Fbar = cp.sum(F[:, 1:], axis=0) / N
    J = (p.q * cp.sum_squares(d.p_ref_W / 1e6 - cp.sum(P[:, 1:], axis=0))
         + p.w * p.s * cp.sum_squares(F[:, 1:] - F[:, :-1])
         + p.w * (1 - p.s) * 1e-2 * cp.sum_squares(F[:, 1:] - cp.vstack([Fbar] * N))
         + p.r / 1e12 * cp.sum_squares(c_full[:, 1:] - c_full[:, :-1]))
    prob = cp.Problem(cp.Minimize(J), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    if prob.status != cp.OPTIMAL:
        raise RuntimeError(f"reference solve: {prob.status}")
    return np.asarray(c.value), float(prob.value) * 1e12


def objective_reference(p: QPParameters, d: QPStepData, ct: np.ndarray) -> float:
    """J in SI units of commands ``ct`` (N, M), by a direct loop over k (independent code)."""
    M = ct.shape[1]
    area = math.pi * p.diameter_m**2 / 4
    a = math.exp(-p.h_s / p.tau_s) if p.tau_s > 0 else 0.0
    kP = p.powerscale * 0.5 * p.rho_air_kgm3 * area * d.U_mps**3
    kF = 0.5 * p.rho_air_kgm3 * area * d.U_mps**2
    chat = d.ct_filtered.copy()
    prev_c = d.ct_prev.copy()
    J = 0.0
    for k in range(M):
        J += p.r * float(np.sum((ct[:, k] - prev_c) ** 2))
        F_old = kF * chat
        chat = a * chat + (1 - a) * ct[:, k]
        F = kF * chat
        J += p.q * (d.p_ref_W[k] - float(np.sum(kP * chat))) ** 2
        J += p.w * p.s * float(np.sum((F - F_old) ** 2))
        J += p.w * (1 - p.s) * 1e-2 * float(np.sum((F - F.mean()) ** 2))
        prev_c = ct[:, k]
    return J
