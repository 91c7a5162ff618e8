"""Observers: turn noisy turbine readings into the controller's FarmObservation.

``kalman`` runs one Kalman filter per turbine on its power and thrust readings — the same filter,
with the same settings, that each distributed agent runs — so that a compare of centralized and
distributed control differs only in how the QP is solved. ``measured`` trusts the readings of
disk speed and applied C'_T as they are.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from wfdmpc.config import Scenario
from wfdmpc.control.base import FarmObservation
from wfdmpc.control.sensors import TurbineReadings
from wfdmpc.estimator import EstimatorSettings, TurbineEstimator
from wfdmpc.qp.instance import QPParameters

OBSERVERS = ("kalman", "measured")
# ρ (thrust's square-mean over power's cube-mean rotor speed) moves as wake edges cross the
# rotors: ρ = (F / κ_F ĉ U_disk²)^½ read from the plant changes by a median 0.004 per step (std)
# in paper-9ms and 0.007 in paper256-9ms (up to 0.02 deep in its wake). A walk of 1e-3, the
# first guess, made the gate reject honest samples there (505 of 7424 in a replay of a
# 256-turbine run, 83 with 5e-3). While a turbine is capped the filter holds ρ (see turbine.py).
SHAPE_WALK = 5e-3


class Observer(Protocol):
    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation: ...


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


class KalmanObserver:
    """One :class:`TurbineEstimator` per turbine, started from the first readings."""

    def __init__(self, params: QPParameters, settings: EstimatorSettings) -> None:
        self.params, self.settings = params, settings
        self.estimators: list[TurbineEstimator] | None = None
        self.rejected = 0
        self._pending: dict[str, np.ndarray] | None = None  # a state to start from (set_state)

    @property
    def rejections(self) -> list[int]:
        """Gate rejections per turbine since the filters started (or were restored)."""
        return [e.n_rejected for e in self.estimators or []]

    def state(self) -> dict[str, np.ndarray]:
        """Every turbine's filter state stacked (arrays with a leading turbine axis)."""
        if self.estimators is None:
            raise ValueError("the observer has not started yet (no readings seen)")
        states = [e.state() for e in self.estimators]
        return {k: np.stack([st[k] for st in states]) for k in states[0]}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Start from :meth:`state` (applied when the first readings arrive)."""
        self._pending = {k: np.asarray(v) for k, v in state.items()}

    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation:
        n = readings.power_W.size
        if self.estimators is None:
            self.estimators = [
                TurbineEstimator(self.params, self.settings,
                                 U0=max(float(readings.U_disk_mps[i]), 0.5),
                                 ct0=float(readings.ct_applied[i])) for i in range(n)]
            if self._pending is not None:
                n_state = len(next(iter(self._pending.values())))  # leading turbine axis
                if n_state != n:
                    raise ValueError(f"observer state has {n_state} turbines, the readings {n}")
                for i, est in enumerate(self.estimators):
                    est.set_state({k: v[i] for k, v in self._pending.items()})
                self._pending = None
        U = np.empty(n)
        ct = np.empty(n)
        for i, est in enumerate(self.estimators):
            e = est.step(float(readings.ct_command[i]),
                         **readings_for(self.settings, readings.power_W[i], readings.thrust_N[i],
                                        readings.ct_applied[i], readings.U_disk_mps[i]))
            U[i], ct[i] = e.U_mps, e.ct_filtered
            self.rejected += int(e.rejected)
        return FarmObservation(time_s=time_s, U_mps=U, ct_filtered=ct, ct_prev=ct_prev.copy())


class MeasuredObserver:
    """The readings as they are (no filtering)."""

    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation:
        return FarmObservation(time_s=time_s, U_mps=readings.U_disk_mps.copy(),
                               ct_filtered=readings.ct_applied.copy(), ct_prev=ct_prev.copy())


def make_observer(scenario: Scenario, params: QPParameters) -> Observer:
    kind = scenario.control.observer
    if kind == "kalman":
        return KalmanObserver(params, estimator_settings(scenario))
    if kind == "measured":
        return MeasuredObserver()
    raise ValueError(f"observer '{kind}' unknown (allowed: {', '.join(OBSERVERS)})")
