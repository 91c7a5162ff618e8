"""The rated cap stays feasible through a gust, and every solver sees the same loosened bound."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus
from wfdmpc.qp.prediction import constraint_violations, predict, rated_ct_bound
from wfdmpc.qp.registry import make_solver


def _gust():
    # turbine 0: U jumped to 12 m/s at C'_T 2 (~13 MW): the cap cannot be met for a few steps;
    # turbines 1, 2: well below rated, the cap is the plain P_rated/(κ_P U³) or inactive.
    return QPStepData(U_mps=np.array([12.0, 7.0, 6.0]), ct_filtered=np.array([2.0, 1.5, 1.5]),
                      ct_prev=np.array([2.0, 1.5, 1.5]), p_ref_W=np.full(10, 1.2e7))


def test_bound_is_the_cap_where_reachable_and_the_fastest_fall_elsewhere():
    p = QPParameters(p_rated_W=5e6)
    d = _gust()
    gain = p.kappa_P * d.U_mps**3
    bound = rated_ct_bound(p, gain, d.ct_filtered, d.ct_prev)
    cap = p.p_rated_W / gain
    np.testing.assert_allclose(bound[1:], np.broadcast_to(cap[1:, None], (2, 10)))
    fastest = np.clip(2.0 - 0.2 * np.arange(1, 11), p.ct_min, p.ct_max)
    lowest = predict(p, QPStepData(d.U_mps[:1], d.ct_filtered[:1], d.ct_prev[:1], d.p_ref_W),
                     fastest[None, :]).ct_filtered[0, 1:]
    np.testing.assert_allclose(bound[0], np.maximum(cap[0], lowest), rtol=1e-8)
    assert bound[0, 0] > cap[0] and np.all(np.diff(bound[0]) < 0)  # falls as fast as allowed
    assert rated_ct_bound(QPParameters(), gain, d.ct_filtered, d.ct_prev) is None


@pytest.mark.parametrize("method", ["clarabel", "cvxpy", "admm"])
def test_solvers_agree_through_a_gust(method):
    p = QPParameters(p_rated_W=5e6)
    d = _gust()
    ref = make_solver("clarabel", p, 3).solve(d)
    sol = make_solver(method, p, 3).solve(d)
    assert sol.status is SolveStatus.OPTIMAL and ref.status is SolveStatus.OPTIMAL
    np.testing.assert_allclose(sol.ct, ref.ct, atol=1e-3)
    # the gusted turbine sheds load as fast as the rate limit allows at first
    np.testing.assert_allclose(sol.ct[0, :3], [1.8, 1.6, 1.4], atol=2e-3)
    v = constraint_violations(p, d, sol.ct)
    assert max(v["ct_min"], v["ct_max"], v["rate"]) <= 1e-7
