"""The ADMM settings of a scenario (one place, shared by agents, aggregator and benchmarks)."""

from __future__ import annotations

import math

from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.config import Scenario


def admm_settings(scenario: Scenario) -> AdmmSettings:
    """The scenario's ADMM settings; the wall-time cap applies in real-time mode only (in
    simulation every step iterates to the tolerance, bounded by the iteration cap)."""
    d = scenario.distributed
    return AdmmSettings(eps_abs=d.eps_abs, eps_rel=d.eps_rel, max_iterations=d.max_iterations,
                        max_wall_s=d.max_wall_s if d.real_time else math.inf,
                        acceleration=d.acceleration)
