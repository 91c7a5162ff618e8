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
    power_noise_rel, thrust_noise_rel (≥ 0, default 0): noise proportional to the reading, as
        the sensors make it; the standard deviation used is ``sqrt((rel·ẑ)² + absolute²)`` with
        ẑ the predicted reading, so a derated turbine's small readings keep their weight (with
        only an absolute level set from a typical reading, a turbine at C'_T = 0.2 learns U from
        a sample ten times less than it could).
    shape_walk (≥ 0, default 0): with > 0 a third state ρ, the ratio of the rotor's
        square-mean speed (what thrust sees) to its cube-mean speed U (what power sees),
        ``F = κ_F ĉ (ρ U)²``, ln ρ a random walk of this standard deviation per step; power then
        sets U and thrust ρ, so thrust no longer biases U across a wake's shear, and a capped
        turbine keeps learning U from its thrust with the last ρ (0: no such state, ρ = 1).
    adaptive (default True): innovation-based adaptation of the U random walk (covariance
        matching, Mohamed & Schwarz 1999): ``C_ν ← (1 − λ) C_ν + λ ν νᵀ``, ``Q_U = [K C_ν Kᵀ]_UU``
        (of ln U, the filter's state) clipped to [(U_walk_mps/Û)², (U_walk_max_mps/Û)²]; False
        keeps the walk at U_walk_mps (the first release).
    adapt_forgetting (in (0, 1], default 0.05): λ, about 1/λ steps of memory.
    U_walk_max_mps (> 0, default 1.5): largest adapted random-walk standard deviation per step.
    gate_recovery_steps (≥ 1, default 3, or None): after this many rejections in a row the
        filter stops trusting its prior: it resets the U variance to U_var0 and takes the sample
        (a filter whose prior has drifted would otherwise reject every sample after it).
    rated_power_W (> 0 or None, default None): the turbine's rated cap in the power model
        ``P = min(κ_P U³ ĉ, P_rated)``; a capped reading then says nothing of U, and the filter
        learns U from the other measurements instead of biasing it (None: no cap in the model).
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
    power_noise_rel: float = 0.0
    thrust_noise_rel: float = 0.0
    shape_walk: float = 0.0
    adaptive: bool = True
    adapt_forgetting: float = 0.05
    U_walk_max_mps: float = 1.5
    gate_recovery_steps: int | None = 3
    rated_power_W: float | None = None

    def __post_init__(self) -> None:
        meas = tuple(self.measurements)
        object.__setattr__(self, "measurements", meas)
        if not meas or len(set(meas)) != len(meas) or not set(meas) <= set(MEASUREMENTS):
            raise ValueError(f"measurements = {meas!r} must be a non-empty set of distinct names "
                             f"from {MEASUREMENTS}")
        positive = ("power_noise_W", "thrust_noise_N", "ct_noise", "U_noise_mps", "U_walk_mps",
                    "ct_process", "U_var0", "ct_var0", "U_walk_max_mps")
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
        if not (math.isfinite(self.shape_walk) and 0 <= self.shape_walk <= 0.1):
            raise ValueError(f"EstimatorSettings.shape_walk = {self.shape_walk!r} is out of "
                             "range (allowed: [0, 0.1])")
        for name in ("power_noise_rel", "thrust_noise_rel"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value < 1):
                raise ValueError(f"EstimatorSettings.{name} = {value!r} is out of range "
                                 "(allowed: [0, 1))")
        if not 0 < self.adapt_forgetting <= 1:
            raise ValueError(f"EstimatorSettings.adapt_forgetting = {self.adapt_forgetting!r} is "
                             "out of range (allowed: (0, 1])")
        if self.U_walk_max_mps < self.U_walk_mps:
            raise ValueError(f"EstimatorSettings.U_walk_max_mps = {self.U_walk_max_mps!r} is out "
                             f"of range (allowed: ≥ U_walk_mps = {self.U_walk_mps})")
        r = self.gate_recovery_steps
        if r is not None and not (isinstance(r, int) and r >= 1):
            raise ValueError(f"EstimatorSettings.gate_recovery_steps = {r!r} is out of range "
                             "(allowed: an integer ≥ 1 or None)")
        p = self.rated_power_W
        if p is not None and not (math.isfinite(p) and p > 0):
            raise ValueError(f"EstimatorSettings.rated_power_W = {p!r} is out of range "
                             "(allowed: > 0 W or None)")
        if self.sigma_beta < 0:
            raise ValueError(f"EstimatorSettings.sigma_beta = {self.sigma_beta!r} is out of "
                             "range (allowed: ≥ 0)")
