"""Scenario section of the turbine sensors: the noise on what the plant reports."""

from __future__ import annotations

from wfdmpc.config.base import Section, field


class SensorsConfig(Section):
    power_noise_rel: float = field(0.01, doc="power measurement noise, std as a fraction of the "
                                   "reading", ge=0.0, le=0.5)
    thrust_noise_rel: float = field(0.01, doc="thrust measurement noise, std as a fraction of the "
                                    "reading", ge=0.0, le=0.5)
    speed_noise_mps: float = field(0.2, doc="rotor-disk wind speed measurement noise (std)",
                                  unit="m/s", ge=0.0, le=10.0)
    ct_noise: float = field(0.0, doc="applied C'_T measurement noise (std)", ge=0.0, le=1.0)
    seed: int = field(3, doc="seed of the measurement noise", ge=0, le=2**32 - 1)
