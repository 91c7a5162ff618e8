"""``summary.json`` of a closed-loop run: the paper's metrics over the recorded window."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wfdmpc.metrics import summarise
from wfdmpc.qp.instance import QPParameters

if TYPE_CHECKING:
    from wfdmpc.closedloop.loop import History


def run_summary(meta: dict, history: History, params: QPParameters, wall_s: float,
                status: str) -> dict:
    """Metrics of the steps recorded so far; ``status``: incomplete (so far), complete, failed."""
    out = {**meta, "status": status, "steps": history.steps, "wall_s": wall_s}
    if history.steps < 2:
        return out
    metrics = summarise(
        P_W=history.array("power_W"), F_N=history.array("thrust_N"),
        ct_cmd=history.array("ct_command"), p_ref_W=history.array("p_ref_W"),
        h_s=params.h_s, ct_min=params.ct_min, ct_max=params.ct_max, dct_max=params.dct_max)
    solve = history.array("solve_s")
    plant = history.array("plant_step_s")
    out.update(metrics)
    out["mpc_solve_s_median"] = float(np.median(solve))
    out["mpc_solve_s_max"] = float(np.max(solve))
    out["plant_step_s_median"] = float(np.median(plant))
    out["farm_power_mean_W"] = float(np.mean(history.array("farm_power_W")))
    out["p_ref_mean_W"] = float(np.mean(history.array("p_ref_W")))
    return out
