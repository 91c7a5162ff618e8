"""Turbine sensors: the plant's exact outputs plus seeded Gaussian measurement noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfdmpc.config.sensors import SensorsConfig


@dataclass(frozen=True)
class TurbineReadings:
    """Noisy readings of all turbines, shapes (N,)."""

    power_W: np.ndarray
    thrust_N: np.ndarray
    U_disk_mps: np.ndarray
    ct_applied: np.ndarray
    ct_command: np.ndarray  # the C'_T command the turbine applied over the step (its own, exact)


class Sensors:
    """Adds independent noise per turbine and step; one seeded stream for the whole farm."""

    def __init__(self, config: SensorsConfig) -> None:
        self.config = config
        self._rng = np.random.default_rng(config.seed)

    def read(self, power_W: np.ndarray, thrust_N: np.ndarray, U_disk_mps: np.ndarray,
             ct_applied: np.ndarray, ct_command: np.ndarray) -> TurbineReadings:
        c, g = self.config, self._rng
        n = np.shape(power_W)
        return TurbineReadings(
            power_W=np.maximum(power_W * (1 + c.power_noise_rel * g.standard_normal(n)), 0.0),
            thrust_N=np.maximum(thrust_N * (1 + c.thrust_noise_rel * g.standard_normal(n)), 0.0),
            U_disk_mps=np.maximum(U_disk_mps + c.speed_noise_mps * g.standard_normal(n), 0.0),
            ct_applied=np.maximum(ct_applied + c.ct_noise * g.standard_normal(n), 0.0),
            ct_command=np.asarray(ct_command, dtype=float).copy(),
        )
