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
from wfdmpc.control.filter_settings import estimator_settings, readings_for
from wfdmpc.control.sensors import TurbineReadings
from wfdmpc.estimator import TurbineEstimator
from wfdmpc.estimator.settings import EstimatorSettings
from wfdmpc.qp.instance import QPParameters

OBSERVERS = ("kalman", "measured")
class Observer(Protocol):
    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation: ...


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
