"""Scenario section of the grid signals: power command and measured frequency (docs/design.md §3).

The numerical side lives in :mod:`wfdmpc.signals`; this module only describes and validates.
"""

from __future__ import annotations

from typing import Literal

from pydantic import field_validator

from wfdmpc.config.base import Section, field

POWER_SOURCES = ("builtin",)
FREQUENCY_SOURCES = ("builtin", "nominal")


def _check_source(value: str, keywords: tuple[str, ...], columns: str) -> str:
    """A source is one of ``keywords`` or the path of a ``.csv`` file (typos are refused)."""
    text = value.strip()
    if text in keywords:
        return text
    if not text.lower().endswith(".csv"):
        import difflib

        close = difflib.get_close_matches(text, list(keywords), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ValueError(
            f"must be one of {', '.join(repr(k) for k in keywords)} or the path of a .csv file "
            f"with columns {columns}{hint}")
    return text


# Largest |P_ref| (W) a QP instance may carry: 30 GW, about 100 times the 64-turbine farm. Every
# method solves references up to here (tests/qp/test_qp_robustness.py); at 1e11 W and 25 m/s
# cvxpy's Clarabel stops at "inaccurate" and at 3e11 W fails. A CSV command is held to
# [0, MAX_REFERENCE_W].
MAX_REFERENCE_W = 3e10


class PowerCommandConfig(Section):
    source: str = field("builtin", doc="'builtin' (RegD-like) or the path of a CSV file "
                        "(time_s, power_W; linear interpolation)")
    base_fraction: float = field(0.8, doc="built-in: mean command as a fraction of the farm's "
                                 "available (greedy) power", ge=0.0, le=1.0)
    band_fraction: float = field(0.1, doc="built-in: regulation band as a fraction of the "
                                 "available power", ge=0.0, le=1.0)
    hold_s: float = field(2.0, doc="built-in: the regulation signal is held this long",
                          unit="s", gt=0.0, le=600.0)
    bandwidth_Hz: float = field(0.01, doc="built-in: corner frequency of the regulation signal",
                                unit="Hz", gt=0.0, le=1.0)
    seed: int = field(1, doc="built-in: seed of the regulation signal", ge=0, le=2**32 - 1)

    @field_validator("source")
    @classmethod
    def _source(cls, value: str) -> str:
        return _check_source(value, POWER_SOURCES, "time_s, power_W")


class FrequencyConfig(Section):
    source: str = field("builtin", doc="'builtin' (swing-equation grid with a generation-loss "
                        "event), 'nominal' (constant f0) or a CSV path (time_s, frequency_Hz)")
    f0_Hz: float = field(50.0, doc="nominal grid frequency", unit="Hz", gt=0.0, le=100.0)
    K_D_W_per_Hz: float = field(50e6, doc="droop gain", unit="W/Hz", ge=0.0, le=1e10)
    K_I_Ws_per_Hz: float = field(10e6, doc="virtual-inertia gain", unit="W s/Hz", ge=0.0,
                                 le=1e10)
    sample_Hz: float = field(10.0, doc="PMU sample rate", unit="Hz", ge=10.0, le=1000.0)
    noise_Hz: float = field(0.002, doc="built-in grid: PMU measurement noise (standard "
                            "deviation); not added to 'nominal' or CSV frequency", unit="Hz",
                            ge=0.0, le=1.0)
    derivative_tau_s: float = field(1.0, doc="time constant of the df/dt filter", unit="s",
                                    gt=0.0, le=60.0)
    inertia_H_s: float = field(5.0, doc="built-in grid: inertia constant", unit="s", gt=0.0,
                               le=60.0)
    damping_pu: float = field(1.0, doc="built-in grid: load damping (pu power / pu frequency)",
                              ge=0.0, le=100.0)
    droop_R_pu: float = field(0.05, doc="built-in grid: governor droop of the other units",
                              gt=0.0, le=1.0)
    # 1 s: with the single-lag governor a slower lag is under-damped (ζ = 0.22 at 8 s) and
    # the frequency overshoots above f0 after a loss, which real grids do not show
    governor_tau_s: float = field(1.0, doc="built-in grid: governor/turbine time constant "
                                  "(a 5 % loss gives a 49.80 Hz nadir at 1 s, 49.55 Hz at 8 s)",
                                  unit="s", gt=0.0, le=600.0)
    event_time_s: float = field(100.0, doc="built-in grid: time of the generation loss "
                                "(from the start of the controlled window)", unit="s", ge=0.0,
                                le=1e6)
    loss_pu: float = field(0.05, doc="built-in grid: lost generation (pu of system base)",
                           ge=0.0, le=1.0)
    seed: int = field(2, doc="seed of the PMU noise", ge=0, le=2**32 - 1)

    @field_validator("source")
    @classmethod
    def _source(cls, value: str) -> str:
        return _check_source(value, FREQUENCY_SOURCES, "time_s, frequency_Hz")


class ReferenceConfig(Section):
    power_command: PowerCommandConfig = field(default_factory=PowerCommandConfig,
                                              doc="dispatch command P_cmd")
    frequency: FrequencyConfig = field(default_factory=FrequencyConfig,
                                       doc="measured grid frequency and the frequency block")
    horizon_preview: Literal["hold", "oracle"] = field(
        "hold", doc="what the MPC sees of P_ref over its horizon: 'hold' (causal: P_ref held at "
        "its present value, the future frequency is unknown) or 'oracle' (the true future "
        "P_ref, non-causal, for comparisons with an offline reference as in the paper)")
