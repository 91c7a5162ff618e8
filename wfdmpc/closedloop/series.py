"""The time series every closed-loop run records (one place, shared by all modes)."""

from __future__ import annotations

from wfdmpc.io.timeseries import SeriesSpec

RUN_SERIES: list[SeriesSpec] = [
    SeriesSpec("power_W", "W", "turbine power (plant, exact)"),
    SeriesSpec("thrust_N", "N", "turbine axial force F_i (plant, exact)"),
    SeriesSpec("ct_applied", "1", "applied (lagged) C'_T in the plant"),
    SeriesSpec("ct_command", "1", "C'_T command c_i(0) chosen by the controller"),
    SeriesSpec("power_setpoint_W", "W", "power setpoint P_i* sent to the turbine"),
    SeriesSpec("U_disk_mps", "m/s", "rotor-disk wind speed (plant, exact)"),
    SeriesSpec("U_est_mps", "m/s", "rotor-disk wind speed the controller used"),
    SeriesSpec("farm_power_W", "W", "farm power, sum of turbine powers", per_turbine=False),
    SeriesSpec("p_ref_W", "W", "farm power reference P_ref (eq. 5)", per_turbine=False),
    SeriesSpec("p_cmd_W", "W", "dispatch command P_cmd", per_turbine=False),
    SeriesSpec("f_Hz", "Hz", "measured grid frequency", per_turbine=False),
    SeriesSpec("u_inflow_mps", "m/s", "lateral mean inflow speed", per_turbine=False),
    SeriesSpec("solve_s", "s", "controller wall time this step", per_turbine=False),
    SeriesSpec("plant_step_s", "s", "plant wall time this step", per_turbine=False),
]
