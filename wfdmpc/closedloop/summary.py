"""``summary.json`` of a closed-loop run: the paper's metrics over the recorded window."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wfdmpc.qp.instance import QPParameters

if TYPE_CHECKING:
    from wfdmpc.closedloop.loop import History


def run_summary(meta: dict, history: History, params: QPParameters, wall_s: float,
                status: str) -> dict:
    """Metrics of the steps recorded so far; ``status``: incomplete (so far), complete, failed."""
    from wfdmpc.metrics import summarise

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
    out.update(estimate_errors(history.array("U_est_ms"), history.array("U_disk_ms")))
    out["farm_power_mean_W"] = float(np.mean(history.array("farm_power_W")))
    out["p_ref_mean_W"] = float(np.mean(history.array("p_ref_W")))
    return out


def estimate_errors(U_est_ms: np.ndarray, U_disk_ms: np.ndarray) -> dict:
    """Wind-speed estimate errors per turbine, arrays (T, N) of the recorded steps (m/s).

    Record t holds the estimate the controller used in step t, made from the readings of step
    t − 1, whose rotor speed (resolved flow plus any ambient field) is record t − 1's
    ``U_disk_ms``: ``u_estimate_rms_error_mps`` pairs those (the estimator's own error);
    ``u_estimate_rms_error_ahead_mps`` pairs the estimate with the speed of the step it is used
    in (adds the one-step change the controller cannot know). NaN estimates (a distributed
    run's plant does not see them) give no keys.
    """
    if U_est_ms.shape[0] < 2 or not np.all(np.isfinite(U_est_ms)):
        return {}
    own = np.sqrt(np.mean((U_est_ms[1:] - U_disk_ms[:-1]) ** 2, axis=0))
    ahead = np.sqrt(np.mean((U_est_ms - U_disk_ms) ** 2, axis=0))
    return {"u_estimate_rms_error_mps_max": float(np.max(own)),
            "u_estimate_rms_error_mps_worst_turbine": int(np.argmax(own)),
            "u_estimate_rms_error_mps": own.tolist(),
            "u_estimate_rms_error_ahead_mps_max": float(np.max(ahead))}
