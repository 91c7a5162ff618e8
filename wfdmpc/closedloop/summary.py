"""The fixed fields of a closed-loop run's ``summary.json`` (metrics: :mod:`wfdmpc.io.recorder`)."""

from __future__ import annotations

import numpy as np

from wfdmpc.config import Scenario
from wfdmpc.io.run_summary import RunSummary


def run_base(scenario: Scenario, mode: str, n_turbines: int, available_W: float) -> RunSummary:
    """What a run is before its first step: scenario, mode, size, weights, wind, P_avail."""
    return RunSummary(scenario=scenario.name, mode=mode, turbines=n_turbines,
                      steps_planned=scenario.controlled_steps, h_s=scenario.plant.time.h,
                      w=scenario.control.w, s=scenario.control.s,
                      u_inf_mps=scenario.plant.site.u_inf, available_power_W=available_W,
                      warmup_s=scenario.run.warmup_s)


def estimate_errors(U_est_mps: np.ndarray, U_disk_mps: np.ndarray) -> dict:
    """Wind-speed estimate errors per turbine, arrays (T, N) of the recorded steps (m/s).

    Record t holds the estimate the controller used in step t, made from the readings of step
    t − 1, whose rotor speed (resolved flow plus any ambient field) is record t − 1's
    ``U_disk_mps``: ``u_estimate_rms_error_mps`` pairs those (the estimator's own error);
    ``u_estimate_rms_error_ahead_mps`` pairs the estimate with the speed of the step it is used
    in (adds the one-step change the controller cannot know). NaN estimates (a distributed
    run's plant does not see them) give no keys.
    """
    if U_est_mps.shape[0] < 2 or not np.all(np.isfinite(U_est_mps)):
        return {}
    own = np.sqrt(np.mean((U_est_mps[1:] - U_disk_mps[:-1]) ** 2, axis=0))
    ahead = np.sqrt(np.mean((U_est_mps - U_disk_mps) ** 2, axis=0))
    return {"u_estimate_rms_error_mps_max": float(np.max(own)),
            "u_estimate_rms_error_mps_worst_turbine": int(np.argmax(own)),
            "u_estimate_rms_error_mps": own.tolist(),
            "u_estimate_rms_error_ahead_mps_max": float(np.max(ahead))}
