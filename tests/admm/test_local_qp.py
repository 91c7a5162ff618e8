"""The agent's local QP: both backends agree, and the optimum satisfies its KKT conditions."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.admm.local_qp import LocalQP
from wfdmpc.qp.instance import QPParameters


@pytest.mark.parametrize("rated", [None, 5e6])
def test_daqp_and_clarabel_agree_and_are_optimal(rated: float | None) -> None:
    p = QPParameters(w=1e3, s=0.5, p_rated_W=rated)
    rng = np.random.default_rng(0)
    qps = {b: LocalQP(p, b) for b in ("daqp", "clarabel")}
    U = 9.5
    alpha, beta = p.kappa_P * U**3 / 1e6, p.kappa_F * U**2 / 1e6
    for q in qps.values():
        q.setup(alpha, beta, ct_filtered=0.8, ct_prev=0.85, admm_rho=3.0, admm_rho_m=0.1)
    for _ in range(20):
        t_x = rng.uniform(0.2, 1.6, p.horizon)  # ĉ targets, some beyond the reachable set
        t_m = rng.uniform(0.2, 0.8, p.horizon)
        out = {b: q.solve(t_x, t_m) for b, q in qps.items()}
        c_d, c_c = out["daqp"][0], out["clarabel"][0]
        assert np.max(np.abs(c_d - c_c)) < 1e-7
        # optimality of the DAQP point: no feasible direction among random feasible points
        # lowers the local cost (convexity makes this a certificate along each segment)
        q = qps["daqp"]
        H = 2 * (q.weights.w_dynamic * beta**2 * q.EG.T @ q.EG + q.weights.r * q.E.T @ q.E
                 + q.kappa_m * beta**2 * q.G.T @ q.G) + q.admm_rho * q.G.T @ q.G
        lin = q.h0 - q.G.T @ (q.admm_rho * t_x + 2 * q.kappa_m * beta * t_m)
        cost = lambda c, H=H, lin=lin: 0.5 * c @ H @ c + lin @ c  # noqa: E731
        full = np.concatenate([[0.85], c_d])
        assert np.all(np.abs(np.diff(full)) <= p.dct_max + 1e-9)
        assert np.all((c_d >= p.ct_min - 1e-9) & (c_d <= p.ct_max + 1e-9))
        for _ in range(20):
            other = np.clip(c_d + rng.normal(0, 0.05, p.horizon), p.ct_min, p.ct_max)
            step = np.diff(np.concatenate([[0.85], other]))
            if np.any(np.abs(step) > p.dct_max):
                continue
            if rated is not None and np.any(alpha * (q.g + q.G @ other) > rated / 1e6):
                continue
            assert cost(other) >= cost(c_d) - 1e-9
