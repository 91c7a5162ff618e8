"""The MPC controller: first command applied, eq. 12 setpoint, fallback if the cap is infeasible."""

from __future__ import annotations

import numpy as np

from wfdmpc.control.base import FarmObservation
from wfdmpc.control.mpc import MpcController
from wfdmpc.qp.instance import QPParameters, SolveStatus
from wfdmpc.qp.prediction import constraint_violations


def test_applies_first_command_within_constraints():
    params = QPParameters(p_rated_W=5e6)
    U = np.array([7.5, 7.0, 6.5])  # all below rated at their current C'_T
    obs = FarmObservation(0.0, U, np.array([1.5, 1.8, 2.0]), np.array([1.5, 1.8, 2.0]))
    ctl = MpcController(params, 3)
    p_ref = np.full(10, 0.8 * np.sum(params.kappa_P * U**3 * 2.0))
    act = ctl.compute(obs, p_ref)
    assert act.status is SolveStatus.OPTIMAL
    np.testing.assert_array_equal(act.ct_command, act.plan_ct[:, 0])
    data = ctl.step_data(obs, p_ref)
    assert max(constraint_violations(params, data, act.plan_ct).values()) <= 1e-7
    a = params.lag_a
    ct_next = a * obs.ct_filtered + (1 - a) * act.ct_command
    np.testing.assert_allclose(act.power_setpoint_W, params.kappa_P * U**3 * ct_next)


def test_unreachable_rated_cap_sheds_load_as_fast_as_allowed():
    params = QPParameters(p_rated_W=5e6)
    U = np.array([12.0])  # at C'_T = 2 this turbine makes ~13 MW: the cap cannot be met at k = 1
    obs = FarmObservation(0.0, U, np.array([2.0]), np.array([2.0]))
    act = MpcController(params, 1).compute(obs, np.full(10, 5e6))
    assert act.status is SolveStatus.OPTIMAL
    # the fastest allowed decrease: 0.2 per step from c(-1) = 2
    np.testing.assert_allclose(act.plan_ct[0, :3], [1.8, 1.6, 1.4], atol=1e-6)
