"""Open-loop runs at fixed C'_T from a uniform start, no lag, no spin-up (WFSim's open loop)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from plant.farm import PlantMeasurement, WindFarm

if TYPE_CHECKING:
    from wfdmpc.config import PlantConfig


def simulate_open_loop(config: PlantConfig, ct: np.ndarray | float, steps: int,
                       on_step: Callable[[PlantMeasurement], None] | None = None) -> dict:
    """Run ``steps`` steps at C'_T ``ct`` (one value or one per turbine) applied directly.

    Returns a JSON-ready dict: the last step's ``power_W`` and ``thrust_N`` per turbine (W, N),
    ``farm_power_W``, ``U_disk_mps``, ``steps``, ``time_s``, ``wall_s_per_step`` (median over the
    steps after the first, which carries one-off setup costs), ``unknowns`` and the grid size.
    """
    if steps < 1:
        raise ValueError(f"steps must be ≥ 1, got {steps}")
    farm = WindFarm(config, lag=False)
    walls = []
    m = None
    for _ in range(steps):
        t0 = time.perf_counter()
        m = farm.step_ct(ct)
        walls.append(time.perf_counter() - t0)
        if on_step is not None:
            on_step(m)
    assert m is not None
    timed = walls[1:] if len(walls) > 1 else walls
    return {
        "steps": steps, "time_s": m.time_s, "ct": m.ct_applied.tolist(),
        "power_W": m.power_W.tolist(), "thrust_N": m.thrust_N.tolist(),
        "farm_power_W": float(np.sum(m.power_W)), "U_disk_mps": m.U_disk_mps.tolist(),
        "wall_s_per_step": float(np.median(timed)), "unknowns": farm.unknowns,
        "grid": [farm.grid.Nx, farm.grid.Ny],
    }
