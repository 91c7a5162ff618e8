"""Scenario section of the farm controller: the MPC weights and horizon (docs/design.md §4)."""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from wfdmpc.config.base import Section, field


class ControlConfig(Section):
    mode: Literal["centralized", "proportional", "distributed"] = field(
        "centralized", doc="how the farm reference is split: the farm QP solved centrally, "
        "proportional dispatch, or ADMM among turbine agents")
    horizon: int = field(10, doc="prediction horizon M (steps of h)", ge=1, le=200)
    # The weights' ranges are those where every QP method returns the same optimum in double
    # precision (relative objective within 1e-6): the grid of tests/qp/test_qp_robustness.py.
    # Wider (q to 1e6, r from 0 or to 1e18, w to 1e8) the interior-point methods stall or
    # disagree by up to 1e-4, and r = 0 is not strictly convex (no unique answer).
    q: float = field(1.0, doc="weight of the farm power tracking error (per W^2)", ge=0.0,
                     le=10.0)
    r: float = field(1e12, doc="weight of the C'_T command change", ge=1e10, le=1e15)
    w: float = field(1e3, doc="weight of the fatigue terms (per N^2)", ge=0.0, le=1e4)
    s: float = field(0.5, doc="split of w between dynamic load (s) and load equalisation "
                     "(1 - s)", ge=0.0, le=1.0)
    dct_max: float = field(0.2, doc="largest C'_T command change per step", gt=0.0, le=10.0)
    rated_cap: bool = field(True, doc="constrain predicted power to the rated power")
    observer: Literal["kalman", "measured"] = field(
        "kalman", doc="what the controller uses as U and ĉ(0): a Kalman filter per turbine on "
        "its power and thrust readings, or the raw readings of disk speed and applied C'_T")
    estimator_measurements: list[Literal["power", "thrust", "ct_applied", "U_disk"]] = field(
        default_factory=lambda: ["power", "thrust"],
        doc="what each turbine's Kalman filter measures. Power sees the rotor's cube-mean "
        "speed and thrust its square-mean, so across a wake's shear power+thrust biases U low "
        "(paper-9ms: -0.025 m/s, +0.75 MW tracking bias); power+ct_applied removes that below "
        "rated but learns nothing of U while the power is capped at rated (paper-12ms: RMS "
        "tracking 4.1 MW instead of 2.7 MW); see results/ablation/")
    setpoint: Literal["command", "paper-eq12"] = field(
        "command", doc="power setpoint sent to a turbine: 'command' = κ_P U³ c(0), the power of "
        "the command, which the turbine's own C'_T lag turns into exactly the model's ĉ(1); "
        "'paper-eq12' = κ_P U³ ĉ(1) (paper eq. 12), which with a lagging turbine applies the lag "
        "twice")

    @model_validator(mode="after")
    def _estimator_set(self) -> ControlConfig:
        m = self.estimator_measurements
        if not m or len(set(m)) != len(m):
            raise ValueError(f"estimator_measurements = {m} must be a non-empty list without "
                             "repeats of power, thrust, ct_applied, U_disk")
        return self
