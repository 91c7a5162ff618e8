"""Scenario section of a run: the controlled window and its seed."""

from __future__ import annotations

from wfdmpc.config.base import Section, field


class RunConfig(Section):
    duration_s: float = field(900.0, doc="length of the controlled window after spin-up",
                              unit="s", gt=0.0, le=1e6)
    warmup_s: float = field(
        0.0, doc="the paper's protocol: simulated time after the spin-up under one common "
        "controller (the farm QP with w = 0, s = 1) tracking the reference; every (w, s) run of "
        "the scenario starts its measured window from the same cached state (0 = start from the "
        "spin-up)", unit="s", ge=0.0, le=1e5)
    seed: int = field(0, doc="seed of everything random in the run that has no seed of its own",
                      ge=0, le=2**32 - 1)
