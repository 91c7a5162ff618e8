"""The per-turbine Kalman filter's settings from a scenario, and its readings from a sample.

One place for both, shared by the centralized observer (:mod:`wfdmpc.control.observer`), every
distributed agent, and the plant's setpoint guard, which needs the settings but not the filter
(filterpy and scipy.stats: 0.5 s of a process's start-up).
"""

from __future__ import annotations

import numpy as np

from wfdmpc.config import Scenario
from wfdmpc.estimator.settings import EstimatorSettings

# ρ (thrust's square-mean over power's cube-mean rotor speed) moves as wake edges cross the
# rotors: ρ = (F / κ_F ĉ U_disk²)^½ read from the plant changes by a median 0.004 per step (std)
# in paper-9ms and 0.007 in paper256-9ms (up to 0.02 deep in its wake). A walk of 1e-3, the
# first guess, made the gate reject honest samples there (505 of 7424 in a replay of a
# 256-turbine run, 83 with 5e-3). While a turbine is capped the filter holds ρ (see turbine.py).
SHAPE_WALK = 5e-3


def estimator_settings(scenario: Scenario) -> EstimatorSettings:
    """The per-turbine filter's noise model, matched to the scenario's sensors (one place)."""
    s, t = scenario.sensors, scenario.plant.turbines
    # Typical readings set the absolute noise levels: power and thrust of a turbine at C'_T = 1 in
    # the free stream (the filter only needs the right order of magnitude).
    area = np.pi * t.diameter**2 / 4
    u = scenario.plant.site.u_inf
    p_typ = t.powerscale * 0.5 * scenario.plant.site.rho_air_kgm3 * area * u**3
    f_typ = 0.5 * scenario.plant.site.rho_air_kgm3 * area * u**2
    adaptive = scenario.control.estimator_variant == "adaptive"
    if adaptive:  # the sensors' noise is relative: so is the filter's (absolute floors only)
        return EstimatorSettings(
            measurements=tuple(scenario.control.estimator_measurements),
            power_noise_W=max(1e-3 * s.power_noise_rel * p_typ, 1e3),
            thrust_noise_N=max(1e-3 * s.thrust_noise_rel * f_typ, 1e2),
            power_noise_rel=s.power_noise_rel, thrust_noise_rel=s.thrust_noise_rel,
            ct_noise=max(s.ct_noise, 0.005), U_noise_mps=max(s.speed_noise_mps, 0.05),
            adaptive=True, gate_recovery_steps=3, shape_walk=SHAPE_WALK,
            rated_power_W=t.rated_power_W if t.rated_power_W > 0 else None)
    return EstimatorSettings(  # the first release's filter
        measurements=tuple(scenario.control.estimator_measurements),
        power_noise_W=max(s.power_noise_rel * p_typ, 1e3),
        thrust_noise_N=max(s.thrust_noise_rel * f_typ, 1e2),
        ct_noise=max(s.ct_noise, 0.005), U_noise_mps=max(s.speed_noise_mps, 0.05),
        adaptive=False, gate_recovery_steps=None, rated_power_W=None)


def readings_for(settings: EstimatorSettings, power_W: float, thrust_N: float,
                 ct_applied: float, U_disk_mps: float) -> dict[str, float]:
    """The keyword arguments of ``TurbineEstimator.step`` for the configured measurement set."""
    all_ = {"power": ("power_W", power_W), "thrust": ("thrust_N", thrust_N),
            "ct_applied": ("ct_applied", ct_applied), "U_disk": ("U_disk_mps", U_disk_mps)}
    return {all_[m][0]: float(all_[m][1]) for m in settings.measurements}
