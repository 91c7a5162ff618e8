"""The per-turbine UKF on synthetic data drawn from its own model (truth known)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from wfdmpc.estimator import EstimatorSettings, TurbineEstimator
from wfdmpc.qp.instance import QPParameters

P = QPParameters()


class Truth:
    """The true turbine: U random walk, first-order C'_T lag, noisy P/F (and ĉ, U) samples."""

    def __init__(self, s: EstimatorSettings, U: float, ct: float, seed: int) -> None:
        self.s, self.U, self.ct = s, U, ct
        self.rng = np.random.default_rng(seed)

    def step(self, cmd: float, walk: bool = True) -> dict[str, float]:
        s, rng, a = self.s, self.rng, P.lag_a
        if walk:
            self.U += s.U_walk_mps * rng.standard_normal()
        self.ct = a * self.ct + (1 - a) * cmd + s.ct_process * rng.standard_normal()
        values = {"power_W": P.kappa_P * self.U**3 * self.ct + s.power_noise_W
                  * rng.standard_normal(),
                  "thrust_N": P.kappa_F * self.U**2 * self.ct + s.thrust_noise_N
                  * rng.standard_normal(),
                  "ct_applied": self.ct + s.ct_noise * rng.standard_normal(),
                  "U_disk_mps": self.U + s.U_noise_mps * rng.standard_normal()}
        names = {"power": "power_W", "thrust": "thrust_N", "ct_applied": "ct_applied",
                 "U_disk": "U_disk_mps"}
        return {names[m]: values[names[m]] for m in s.measurements}


def command(k: int) -> float:
    return 1.0 + 0.4 * np.sin(k / 15.0)


def run(settings: EstimatorSettings, steps: int, seed: int = 0, U0: float = 7.0,
        ct0: float = 1.3):
    truth = Truth(settings, U=8.5, ct=1.0, seed=seed)
    est = TurbineEstimator(P, settings, U0=U0, ct0=ct0)
    err, nees, rejected = [], [], []
    for k in range(steps):
        cmd = command(k)
        e = est.step(cmd, **truth.step(cmd))
        d = np.array([e.U_mps - truth.U, e.ct_filtered - truth.ct])
        cov = est.covariance
        assert np.all(np.linalg.eigvalsh(cov) > 0)  # positive definite at every step
        err.append(d)
        nees.append(float(d @ np.linalg.solve(cov, d)))
        rejected.append(e.rejected)
    return np.array(err), np.array(nees), np.array(rejected), est


def test_converges_from_a_wrong_start_to_noise_limited_errors() -> None:
    s = EstimatorSettings()
    err, nees, _, est = run(s, 600)
    assert abs(err[0, 0]) > 0.1  # the start is 1.5 m/s off: one sample does not undo it
    late = err[100:]
    rms_U, rms_ct = np.sqrt(np.mean(late**2, axis=0))
    # noise-limited: P/F gives U to ~U·sqrt((σP/P)² + (σF/F)²) ≈ 0.13 m/s per sample; filtering
    # brings it below that, and both errors agree with the filter's own covariance (NEES ≈ 2)
    assert rms_U < 0.08 and rms_ct < 0.015
    assert np.sqrt(est.covariance[0, 0]) == pytest.approx(rms_U, rel=0.6)
    assert 1.3 < np.mean(nees[100:]) < 3.0


def test_more_measurements_shrink_the_errors() -> None:
    base = EstimatorSettings(gate_probability=None)
    rich = EstimatorSettings(measurements=("power", "thrust", "ct_applied", "U_disk"),
                             gate_probability=None)
    e_base = np.sqrt(np.mean(run(base, 500, seed=3)[0][100:] ** 2, axis=0))
    e_rich = np.sqrt(np.mean(run(rich, 500, seed=3)[0][100:] ** 2, axis=0))
    assert np.all(e_rich < e_base)


def test_tracks_a_step_in_wind_speed() -> None:
    s = EstimatorSettings(U_walk_mps=0.1)
    truth = Truth(s, U=8.0, ct=1.0, seed=5)
    est = TurbineEstimator(P, s, U0=8.0, ct0=1.0)
    errors = []
    for k in range(200):
        if k == 100:
            truth.U = 9.5  # a 1.5 m/s gust front
        cmd = command(k)
        e = est.step(cmd, **truth.step(cmd, walk=False))
        errors.append(e.U_mps - truth.U)
    errors = np.abs(np.array(errors))
    assert errors[100] > 0.5  # the step is seen
    assert np.max(errors[140:]) < 0.25  # and tracked within 40 s
    assert np.mean(errors[160:]) < 0.1


def test_rejects_an_outlier_and_keeps_its_state() -> None:
    s = EstimatorSettings(gate_probability=1e-3)
    truth = Truth(s, U=8.5, ct=1.0, seed=7)
    est = TurbineEstimator(P, s, U0=8.5, ct0=1.0)
    for k in range(150):
        est.step(command(k), **truth.step(command(k)))
    before = est.n_rejected
    meas = truth.step(command(150))
    meas["power_W"] *= 1.5  # a spike: +50 % power
    e = est.step(command(150), **meas)
    assert e.rejected and e.n_rejected == before + 1
    assert e.nis > chi2.ppf(1 - 1e-3, df=2)
    assert abs(e.U_mps - truth.U) < 0.3  # the spike did not drag U


@pytest.mark.parametrize("gate", [1e-2, 5e-2])
def test_false_rejection_rate_matches_the_chi2_tail(gate: float) -> None:
    s = EstimatorSettings(gate_probability=gate)
    _, _, rejected, _ = run(s, 2500, seed=11, U0=8.5, ct0=1.0)
    rate = rejected[50:].mean()
    assert 0.5 * gate < rate < 2.0 * gate


def test_bad_inputs_name_the_field() -> None:
    with pytest.raises(ValueError, match="measurements"):
        EstimatorSettings(measurements=("power", "torque"))
    with pytest.raises(ValueError, match="power_noise_W"):
        EstimatorSettings(power_noise_W=0.0)
    with pytest.raises(ValueError, match="gate_probability"):
        EstimatorSettings(gate_probability=0.7)
    est = TurbineEstimator(P, EstimatorSettings(), U0=8.0, ct0=1.0)
    with pytest.raises(ValueError, match="thrust"):
        est.step(1.0, power_W=3e6)
    with pytest.raises(ValueError, match="U_disk"):
        est.step(1.0, power_W=3e6, thrust_N=4e5, U_disk_mps=8.0)
    with pytest.raises(ValueError, match="U0"):
        est.reset(-1.0, 1.0)
