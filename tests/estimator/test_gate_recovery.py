"""A gate recovery takes the sample with the widened prior: it lands at the sample, not beyond."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.estimator import EstimatorSettings, TurbineEstimator
from wfdmpc.qp.instance import QPParameters

P = QPParameters()


def test_a_gust_the_gate_rejects_is_taken_at_the_recovery_without_overshoot() -> None:
    """A 1 m/s gust front (power and thrust at 1 % noise, C'_T 0.3) is rejected twice, then
    taken at the third rejection with the widened U variance. The update must map the *widened*
    sigma points: mapping those of the narrow prior (as the vectorised measurement function
    once did) sent U to 7.76 m/s for a gust to 6.5 (and 0.85 m/s beyond an agent's true speed
    in a closed loop, where the plant's guard clamped it)."""
    s = EstimatorSettings(gate_probability=1e-3, gate_recovery_steps=3, adaptive=False)
    rng = np.random.default_rng(2)
    U, ct = 5.5, 0.3
    est = TurbineEstimator(P, s, U0=U, ct0=ct)

    def sample(U: float) -> dict[str, float]:
        return {"power_W": P.kappa_P * U**3 * ct * (1 + 0.01 * rng.standard_normal()),
                "thrust_N": P.kappa_F * U**2 * ct * (1 + 0.01 * rng.standard_normal())}

    for _ in range(60):
        est.step(ct, **sample(U))
    U = 6.5
    steps = [est.step(ct, **sample(U)) for _ in range(6)]
    assert [e.rejected for e in steps[:3]] == [True, True, True]  # the third one recovers
    assert abs(steps[0].U_mps - 5.5) < 0.05  # a rejection keeps the state
    assert all(abs(e.U_mps - U) < 0.1 for e in steps[2:]), [e.U_mps for e in steps]


@pytest.mark.parametrize("adaptive", [False, True])
def test_the_filter_step_is_filterpys_stock_ukf_step(adaptive: bool) -> None:
    """The step's shortcuts (numpy's Cholesky factor, the measurement rows and their unscented
    transform computed once, the cross covariance as one product) give filterpy's stock
    computation: a twin whose UKF maps every sigma point through hx, factors with
    scipy.linalg.cholesky and sums the cross covariance point by point. Over a gust that the
    gate rejects and a recovery takes (fixed walk), and with the adaptive walk."""
    import scipy.linalg
    from filterpy.kalman import UnscentedKalmanFilter

    s = EstimatorSettings(gate_probability=1e-3, gate_recovery_steps=3, adaptive=adaptive)
    fast, stock = (TurbineEstimator(P, s, U0=5.5, ct0=0.3) for _ in range(2))
    ukf = stock.ukf
    ukf.points_fn.sqrt = scipy.linalg.cholesky
    del ukf.cross_variance  # filterpy's own method again
    ukf.update = lambda z, R=None, UT=None, hx=None: UnscentedKalmanFilter.update(  # type: ignore[method-assign]
        ukf, z, R=R, hx=stock._hx)
    rng = np.random.default_rng(2)
    ct = 0.3
    for k in range(80):
        U = 5.5 if k < 60 else 6.5
        sample = {"power_W": P.kappa_P * U**3 * ct * (1 + 0.01 * rng.standard_normal()),
                  "thrust_N": P.kappa_F * U**2 * ct * (1 + 0.01 * rng.standard_normal())}
        a, b = fast.step(ct, **sample), stock.step(ct, **sample)
        assert a.rejected == b.rejected, k
        np.testing.assert_allclose(fast.ukf.x, stock.ukf.x, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(fast.ukf.P, stock.ukf.P, rtol=1e-8, atol=1e-16)
    assert adaptive or fast.n_rejected >= 3  # the gust was rejected and recovered from
