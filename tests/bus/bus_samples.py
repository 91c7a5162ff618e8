"""One valid message of every kind (N = 4 turbines, horizon M = 6) and a field-wise comparison."""

from __future__ import annotations

import dataclasses

import numpy as np

from wfdmpc.bus import codec, schema

N_TURBINES = 4
HORIZON = 6
LIMITS = codec.Limits(N_TURBINES, HORIZON)


def sample_messages() -> dict[schema.Kind, schema.Message]:
    """Every kind with distinct, non-round values (so a swapped field would be noticed)."""
    rng = np.random.default_rng(7)
    M = HORIZON
    return {
        schema.Kind.MEASUREMENT: schema.Measurement(
            step=12, time_s=12.0, turbine=3, power_W=4.1e6, thrust_N=5.3e5, ct_applied=1.7,
            ct_command=1.9, U_disk_mps=8.6, ct_held=1.85),
        schema.Kind.SETPOINT: schema.Setpoint(
            step=12, time_s=12.0, turbine=0, power_setpoint_W=3.3e6, ct_command=1.25),
        schema.Kind.REFERENCE: schema.Reference(
            step=5, time_s=5.0, p_ref_W=1.2e7 + 1e5 * rng.standard_normal(M), p_cmd_W=1.19e7,
            f_Hz=49.93, dfdt_Hz_per_s=-0.011, p_ref_now_W=1.21e7),
        schema.Kind.STEP_DATA: schema.StepData(
            step=7, time_s=7.5, turbine=2, U_mps=9.25, ct_filtered=1.61, ct_prev=1.58),
        schema.Kind.ADMM_ITERATE: schema.AdmmIterate(
            step=7, iteration=41, time_s=7.5, turbine=1, power_W=3e6 + 1e4 * rng.random(M),
            mean_force_N=4e5 + 1e3 * rng.random(M), ct=1.5 + 0.1 * rng.random(M),
            extras=np.array([1.5e-3, 2.5e-4, 7.0])),
        schema.Kind.ADMM_BROADCAST: schema.AdmmBroadcast(
            step=7, iteration=41, time_s=7.5, done=True, restart=False, select_iteration=40,
            price=rng.standard_normal(M) * 1e5, mean_force_N=4e5 + rng.standard_normal(M) * 1e3,
            mix=rng.standard_normal(6)),
        schema.Kind.VERIFICATION: schema.Verification(
            step=7, iteration=63, time_s=7.5, converged=True, primal_residual=2.5e-3,
            dual_residual=1.25e-2, max_ct_gap=1.8e-4, rel_objective_gap=-3.2e-7,
            admm_wall_s=0.0625, central_wall_s=0.0175),
        schema.Kind.HOST_ITERATES: schema.HostIterates(
            step=7, iteration=41, time_s=7.5, turbine=1, turbines=np.array([2.0, 3.0]),
            power_W=3e6 + 1e4 * rng.random(2 * M), mean_force_N=4e5 + 1e3 * rng.random(2 * M),
            ct=1.5 + 0.1 * rng.random(2 * M), extras_len=np.array([2.0, 1.0]),
            extras=np.array([1.5e-3, 2.5e-4, 7.0])),
        schema.Kind.HOST_MEASUREMENTS: schema.HostMeasurements(
            step=7, time_s=7.0, turbine=1, turbines=np.array([2.0, 3.0]),
            power_W=np.array([1.25e6, 2.5e6]), thrust_N=np.array([2.5e5, 3.0e5]),
            ct_applied=np.array([1.5, 1.6]), ct_command=np.array([1.4, 1.7]),
            U_disk_mps=np.array([7.5, 8.25]), ct_held=np.array([1.45, 1.65])),
        schema.Kind.HOST_SETPOINTS: schema.HostSetpoints(
            step=7, time_s=7.0, turbine=1, turbines=np.array([2.0, 3.0]),
            power_setpoint_W=np.array([2.5e6, 3.0e6]), ct_command=np.array([1.5, 1.55])),
        schema.Kind.HOST_STEP_DATA: schema.HostStepData(
            step=7, time_s=7.0, turbine=1, turbines=np.array([2.0, 3.0]),
            U_mps=np.array([7.5, 8.25]), ct_filtered=np.array([1.5, 1.55]),
            ct_prev=np.array([1.45, 1.6])),
        schema.Kind.ADMM_DONE: schema.AdmmDone(
            step=7, iteration=23, time_s=7.5, status=0, live=np.array([0.0, 1.0, 3.0])),
        schema.Kind.CONTROL: schema.Control(
            step=8, time_s=8.0, command=schema.Command.STEP),
        schema.Kind.FAULT_EVENT: schema.FaultEvent(
            step=9, time_s=9.0, turbine=2, fault=1, duration_s=12.5),
    }


def assert_same(a: schema.Message, b: schema.Message) -> None:
    """Field by field equality; arrays exactly equal (float64 round trip is lossless)."""
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, tuple):
            assert len(x) == len(y), f.name
            for xi, yi in zip(x, y, strict=True):
                np.testing.assert_array_equal(np.asarray(xi), yi, err_msg=f.name)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y and type(x) is type(y), (f.name, x, y)
