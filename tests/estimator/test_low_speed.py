"""The per-turbine filter deep in a large farm's wake: rotor speeds of 1.5–3 m/s.

The 256-turbine farm (paper256-9ms) has turbines whose cube-mean disk speed is only 1.3–4 m/s
and whose rotors straddle a wake edge, so thrust sees a square-mean speed ρU with ρ ≈ 0.87–0.94
(ρ = F / (κ_F C'_T U²)^½ read from the recorded run); the filter must neither cross U = 0 nor
run off to tens of m/s there. The synthetic turbine below has the scenario's own filter settings
and sensor noise (1 % relative on power and thrust), a C'_T command that moves over the whole
[0.1, 2] range at the rate limit as in the runs, and a disk speed that wanders 0.1 m/s per step.
"""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.config.scenario import load_scenario
from wfdmpc.control.observer import estimator_settings, readings_for
from wfdmpc.control.params import qp_parameters
from wfdmpc.estimator import TurbineEstimator

SCENARIO = load_scenario("paper256-9ms")
PARAMS = qp_parameters(SCENARIO)
SETTINGS = estimator_settings(SCENARIO)
SENSORS = SCENARIO.sensors
STEPS = 300
SETTLE = 20  # the C'_T lag forgets the filter's start within 20 steps (a^20 = 2 %)


class WakeTurbine:
    """A turbine in a deep wake: U mean-reverting in [U_lo, U_hi], ρ drifting in [0.85, 0.95],
    C'_T the first-order lag of a command that random-walks at the rate limit in [0.1, 2]."""

    def __init__(self, U_lo: float, U_hi: float, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.U_lo, self.U_hi = U_lo, U_hi
        self.U = self.rng.uniform(U_lo, U_hi)
        self.rho = 0.9
        self.ct = 2.0  # the spin-up's C'_T
        self.cmd = 2.0

    def step(self) -> tuple[float, dict[str, float]]:
        g, p = self.rng, PARAMS
        mid = 0.5 * (self.U_lo + self.U_hi)
        self.U = float(np.clip(self.U + 0.1 * (mid - self.U) + 0.1 * g.standard_normal(),
                               self.U_lo, self.U_hi))
        self.rho = float(np.clip(self.rho + 0.003 * g.standard_normal(), 0.85, 0.95))
        self.cmd = float(np.clip(self.cmd + g.uniform(-p.dct_max, p.dct_max), 0.1, 2.0))
        self.ct = p.lag_a * self.ct + (1 - p.lag_a) * self.cmd
        power = p.kappa_P * self.U**3 * self.ct
        thrust = p.kappa_F * (self.rho * self.U) ** 2 * self.ct
        reading = dict(power_W=max(power * (1 + SENSORS.power_noise_rel * g.standard_normal()), 0),
                       thrust_N=max(thrust * (1 + SENSORS.thrust_noise_rel
                                              * g.standard_normal()), 0),
                       ct_applied=self.ct, U_disk_mps=max(self.U + SENSORS.speed_noise_mps
                                                          * g.standard_normal(), 0))
        return self.cmd, reading


def track(U_lo: float, U_hi: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Errors U_est − U (m/s) and the true U over STEPS steps, started as the agents start."""
    turbine = WakeTurbine(U_lo, U_hi, seed)
    first = turbine.step()[1]
    est = TurbineEstimator(PARAMS, SETTINGS, U0=max(first["U_disk_mps"], 0.5),
                           ct0=first["ct_applied"])
    err, U = [], []
    for _ in range(STEPS):
        cmd, r = turbine.step()
        e = est.step(cmd, **readings_for(SETTINGS, r["power_W"], r["thrust_N"],
                                         r["ct_applied"], r["U_disk_mps"]))
        assert np.isfinite(e.U_mps) and e.U_mps > 0
        assert np.all(np.linalg.eigvalsh(est.covariance) > 0)
        err.append(e.U_mps - turbine.U)
        U.append(turbine.U)
    return np.array(err), np.array(U)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("band", [(1.5, 2.2), (2.0, 3.0)])
def test_low_speed_estimate_stays_within_noise_limited_bounds(band: tuple[float, float],
                                                              seed: int) -> None:
    err, U = track(*band, seed)
    late, U_late = err[SETTLE:], U[SETTLE:]
    # One power sample at 1 % pins ln U to 1 %/3 (P ∝ U³); following the speed's own wander of
    # 0.1 m/s per step, and ρ's drift that thrust alone cannot tell from U, cost a few per cent
    # at the worst step. Bounds: the worst step within 15 % of U and 0.3 m/s, the RMS within
    # 2 % (several times the one-sample limit); the linear-U filter had 17–32 % and 4–10 %.
    assert np.max(np.abs(late) / U_late) < 0.15
    assert np.max(np.abs(late)) < 0.3
    assert np.sqrt(np.mean((late / U_late) ** 2)) < 0.02
    # From the very first sample (a start from a noisy U_disk, ρ = 1 assumed) the error stays
    # inside the aggregator's plausibility envelope for an honest filter, 0.5 m/s.
    assert np.max(np.abs(err)) < 0.5


def test_snapshot_round_trip_and_a_linear_filter_snapshot_is_refused() -> None:
    turbine = WakeTurbine(1.5, 2.2, seed=9)
    est = TurbineEstimator(PARAMS, SETTINGS, U0=2.0, ct0=2.0)
    samples = [turbine.step() for _ in range(60)]
    for cmd, r in samples[:40]:
        est.step(cmd, **readings_for(SETTINGS, r["power_W"], r["thrust_N"], r["ct_applied"],
                                     r["U_disk_mps"]))
    copy = TurbineEstimator(PARAMS, SETTINGS, U0=5.0, ct0=1.0)
    copy.set_state(est.state())
    for cmd, r in samples[40:]:
        kw = readings_for(SETTINGS, r["power_W"], r["thrust_N"], r["ct_applied"],
                          r["U_disk_mps"])
        a, b = est.step(cmd, **kw), copy.step(cmd, **kw)
        assert a.U_mps == b.U_mps and a.ct_filtered == b.ct_filtered and a.nis == b.nis
    old = {"x": np.array([2.0, 1.5, 0.9]), "P": np.eye(3), "Q": np.eye(3),
           "C_nu": np.eye(2), "consecutive": np.array(0)}  # the linear-U filter's snapshot
    with pytest.raises(ValueError, match="x_ln"):
        copy.set_state(old)
