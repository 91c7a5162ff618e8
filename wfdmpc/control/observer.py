"""Observers: turn noisy turbine readings into the controller's FarmObservation.

``measured`` trusts the readings (disk speed and applied C'_T); ``kalman`` runs one Kalman filter
per turbine on power and thrust (the same filter the distributed agents run), so that a compare of
centralized and distributed control differs only in how the QP is solved.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from wfdmpc.control.base import FarmObservation
from wfdmpc.control.sensors import TurbineReadings


class Observer(Protocol):
    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation: ...


class MeasuredObserver:
    """The readings as they are (no filtering)."""

    def observe(self, time_s: float, readings: TurbineReadings,
                ct_prev: np.ndarray) -> FarmObservation:
        return FarmObservation(time_s=time_s, U_ms=readings.U_disk_ms.copy(),
                               ct_filtered=readings.ct_applied.copy(), ct_prev=ct_prev.copy())
