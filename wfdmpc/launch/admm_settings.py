"""The ADMM settings of a scenario (one place, shared by agents, aggregator and benchmarks)."""

from __future__ import annotations

from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.config import Scenario


def admm_settings(scenario: Scenario) -> AdmmSettings:
    d = scenario.distributed
    return AdmmSettings(eps_abs=d.eps_abs, eps_rel=d.eps_rel, max_iterations=d.max_iterations,
                        max_wall_s=d.max_wall_s, acceleration=d.acceleration)
