"""The fixed fields of a closed-loop run's ``summary.json`` (metrics: :mod:`wfdmpc.io.recorder`)."""

from __future__ import annotations

from wfdmpc.config import Scenario
from wfdmpc.io.run_summary import RunSummary


def run_base(scenario: Scenario, mode: str, n_turbines: int, available_W: float) -> RunSummary:
    """What a run is before its first step: scenario, mode, size, weights, wind, P_avail."""
    return RunSummary(scenario=scenario.name, mode=mode, turbines=n_turbines,
                      steps_planned=scenario.controlled_steps, h_s=scenario.plant.time.h,
                      w=scenario.control.w, s=scenario.control.s,
                      u_inf_mps=scenario.plant.site.u_inf, available_power_W=available_W)
