"""The run summary (``summary.json``): its keys, in one place."""

from __future__ import annotations

# the keys ``wfdmpc run`` prints and the report's headline table shows, in that order
HEADLINE_KEYS = ("status", "mode", "turbines", "steps", "rms_tracking_error_W", "dF_N", "eF_N",
                 "del_m4_N", "del_m10_N", "ct_bound_violations", "ct_rate_violations",
                 "mpc_solve_s_median", "agent_processes", "admm_iterations_mean",
                 "admm_iterations_max", "max_ct_gap_vs_centralized", "max_rel_objective_gap",
                 "verified_steps", "step_wall_s_median", "step_wall_s_max", "agents_dropped",
                 "agents_rejoined", "steps_missed", "bad_messages_dropped", "wall_s")
