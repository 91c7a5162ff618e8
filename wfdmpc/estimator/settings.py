"""Settings of the per-turbine Kalman estimator: measurement set, noise levels, gating."""

from __future__ import annotations

import math
from dataclasses import dataclass

MEASUREMENTS = ("power", "thrust", "ct_applied", "U_disk")


@dataclass(frozen=True)
class EstimatorSettings:
    """Noise model and gating of ``TurbineEstimator`` (SI units, standard deviations per step).

    measurements: which signals the turbine reports, a non-empty subset of
        ("power", "thrust", "ct_applied", "U_disk") (default power and thrust).
    power_noise_W (> 0, default 5e4), thrust_noise_N (> 0, default 1e4), ct_noise (> 0, default
        0.02), U_noise_mps (> 0, default 0.5): measurement noise standard deviations.
    U_walk_mps (> 0, default 0.05): random-walk standard deviation of U per step.
    ct_process (> 0, default 0.005): process noise of the filtered C'_T per step (model error).
    U_var0 (> 0, default 1.0 (m/s)²), ct_var0 (> 0, default 0.04): initial variances.
    gate_probability: false-rejection tail of the χ² innovation gate, in (0, 0.5), or None for no
        gating (default 1e-3).
    sigma_alpha (in (0, 1], default 0.5), sigma_beta (≥ 0, default 2), sigma_kappa (default 0):
        Merwe scaled sigma points.
    """

    measurements: tuple[str, ...] = ("power", "thrust")
    power_noise_W: float = 5e4
    thrust_noise_N: float = 1e4
    ct_noise: float = 0.02
    U_noise_mps: float = 0.5
    U_walk_mps: float = 0.05
    ct_process: float = 0.005
    U_var0: float = 1.0
    ct_var0: float = 0.04
    gate_probability: float | None = 1e-3
    sigma_alpha: float = 0.5
    sigma_beta: float = 2.0
    sigma_kappa: float = 0.0

    def __post_init__(self) -> None:
        meas = tuple(self.measurements)
        object.__setattr__(self, "measurements", meas)
        if not meas or len(set(meas)) != len(meas) or not set(meas) <= set(MEASUREMENTS):
            raise ValueError(f"measurements = {meas!r} must be a non-empty set of distinct names "
                             f"from {MEASUREMENTS}")
        positive = ("power_noise_W", "thrust_noise_N", "ct_noise", "U_noise_mps", "U_walk_mps",
                    "ct_process", "U_var0", "ct_var0")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"EstimatorSettings.{name} = {value!r} is out of range "
                                 "(allowed: > 0)")
        g = self.gate_probability
        if g is not None and not 0 < g < 0.5:
            raise ValueError(f"EstimatorSettings.gate_probability = {g!r} is out of range "
                             "(allowed: (0, 0.5) or None)")
        if not 0 < self.sigma_alpha <= 1:
            raise ValueError(f"EstimatorSettings.sigma_alpha = {self.sigma_alpha!r} is out of "
                             "range (allowed: (0, 1])")
        if self.sigma_beta < 0:
            raise ValueError(f"EstimatorSettings.sigma_beta = {self.sigma_beta!r} is out of "
                             "range (allowed: ≥ 0)")
