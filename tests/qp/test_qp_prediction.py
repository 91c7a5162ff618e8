"""The prediction model and the SI cost against explicit loops written from DESIGN §4."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wfdmpc.qp.instance import QPParameters, QPStepData
from wfdmpc.qp.prediction import (
    constraint_violations,
    lag_matrices,
    objective_SI,
    objective_terms_SI,
    predict,
)


def _data(rng: np.random.Generator, n: int, m: int) -> QPStepData:
    return QPStepData(U_mps=rng.uniform(5, 10, n), ct_filtered=rng.uniform(0.5, 2, n),
                      ct_prev=rng.uniform(0.5, 2, n), p_ref_W=rng.uniform(1e6, 3e7, m))


def _loop_cost(p: QPParameters, d: QPStepData, c: np.ndarray) -> float:
    """J by the recursion, one term at a time, as DESIGN §4 writes it."""
    n, m = c.shape
    a = math.exp(-p.h_s / p.tau_s) if p.tau_s > 0 else 0.0
    area = math.pi * p.diameter_m**2 / 4
    kp, kf = p.powerscale * 0.5 * p.rho_air_kgm3 * area, 0.5 * p.rho_air_kgm3 * area
    chat = [list(d.ct_filtered)]
    for k in range(m):
        chat.append([a * chat[k][i] + (1 - a) * c[i, k] for i in range(n)])
    J = 0.0
    for k in range(1, m + 1):
        P = [kp * d.U_mps[i] ** 3 * chat[k][i] for i in range(n)]
        F = [kf * d.U_mps[i] ** 2 * chat[k][i] for i in range(n)]
        F_prev = [kf * d.U_mps[i] ** 2 * chat[k - 1][i] for i in range(n)]
        F_mean = sum(F) / n
        J += p.q * (d.p_ref_W[k - 1] - sum(P)) ** 2
        J += p.w * (p.s * sum((F[i] - F_prev[i]) ** 2 for i in range(n))
                    + (1 - p.s) * 1e-2 * sum((F[i] - F_mean) ** 2 for i in range(n)))
    for k in range(m):
        for i in range(n):
            prev = d.ct_prev[i] if k == 0 else c[i, k - 1]
            J += p.r * (c[i, k] - prev) ** 2
    return J


@pytest.mark.parametrize("tau", [5.0, 0.0, 2.5])
def test_lag_matrices_reproduce_the_filter_recursion(tau: float) -> None:
    rng = np.random.default_rng(3)
    p = QPParameters(horizon=7, tau_s=tau)
    a_pow, L = lag_matrices(p)
    c0, c = rng.uniform(0, 2), rng.uniform(0, 2, 7)
    a = p.lag_a
    x, expected = c0, [c0]
    for k in range(7):
        x = a * x + (1 - a) * c[k]
        expected.append(x)
    np.testing.assert_allclose(a_pow * c0 + L @ c, expected, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize(("n", "m", "s", "w"), [(1, 1, 0.5, 1e3), (4, 6, 0.0, 1e2),
                                                 (9, 10, 1.0, 1e4), (5, 3, 0.3, 0.0)])
def test_objective_matches_the_loop_form(n: int, m: int, s: float, w: float) -> None:
    rng = np.random.default_rng(n * 100 + m)
    p = QPParameters(horizon=m, s=s, w=w)
    d = _data(rng, n, m)
    c = rng.uniform(0.1, 2.0, (n, m))
    assert objective_SI(p, d, c) == pytest.approx(_loop_cost(p, d, c), rel=1e-12)


def test_prediction_outputs_are_power_and_thrust_of_the_filtered_ct() -> None:
    rng = np.random.default_rng(5)
    p = QPParameters(horizon=4)
    d = _data(rng, 3, 4)
    pred = predict(p, d, rng.uniform(0.1, 2, (3, 4)))
    assert pred.ct_filtered.shape == (3, 5)
    np.testing.assert_allclose(pred.ct_filtered[:, 0], d.ct_filtered)
    np.testing.assert_allclose(pred.power_W / pred.thrust_N,
                               np.repeat((p.powerscale * d.U_mps)[:, None], 5, axis=1))
    # a steady command held at ĉ(0) keeps everything constant: only the rate term from c(−1)
    steady = np.repeat(d.ct_filtered[:, None], 4, axis=1)
    terms = objective_terms_SI(p, d, steady)
    assert terms["dynamic"] == pytest.approx(0.0, abs=1e-6)
    assert terms["rate"] == pytest.approx(p.r * np.sum((d.ct_filtered - d.ct_prev) ** 2))


def test_constraint_violations_name_each_kind() -> None:
    p = QPParameters(horizon=3, p_rated_W=5e6, dct_max=0.2)
    d = QPStepData(U_mps=np.array([8.0, 8.0]), ct_filtered=np.array([1.0, 1.0]),
                   ct_prev=np.array([1.0, 1.0]), p_ref_W=np.full(3, 1e7))
    ok = np.array([[1.0, 1.0, 1.0], [0.9, 0.8, 0.7]])
    kp8 = p.kappa_P * 512
    assert kp8 * 1.0 < 5e6  # the held command is below the cap
    assert constraint_violations(p, d, ok) == {"ct_min": 0.0, "ct_max": 0.0, "rate": 0.0,
                                               "rated_power_W": 0.0}
    bad = np.array([[1.3, 2.3, 2.1], [0.9, 0.05, 0.05]])
    v = constraint_violations(p, d, bad)
    assert v["ct_max"] == pytest.approx(0.3)
    assert v["ct_min"] == pytest.approx(0.05)
    assert v["rate"] == pytest.approx(1.0 - 0.2)  # 1.3 → 2.3
    chat = predict(p, d, bad).ct_filtered[0, 1:]
    assert v["rated_power_W"] == pytest.approx(kp8 * chat.max() - 5e6)


def test_wrong_shapes_are_refused() -> None:
    p = QPParameters(horizon=3)
    d = _data(np.random.default_rng(0), 2, 3)
    with pytest.raises(ValueError, match="shape"):
        objective_SI(p, d, np.ones((2, 4)))
    with pytest.raises(ValueError, match="p_ref_W"):
        objective_SI(QPParameters(horizon=2), d, np.ones((2, 2)))
