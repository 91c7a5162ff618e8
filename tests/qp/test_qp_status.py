"""Every backend status maps to one SolveStatus, and unknown ones are errors, not successes."""

from __future__ import annotations

import clarabel
import cvxpy.settings as cps
import numpy as np
import pytest

from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus
from wfdmpc.qp.prediction import predict, setpoints_W
from wfdmpc.qp.status import _CLARABEL, _CVXPY, from_clarabel, from_cvxpy

CLARABEL_NAMES = [n for n in dir(clarabel.SolverStatus) if n[0].isupper()]


def test_every_clarabel_status_is_mapped() -> None:
    assert set(CLARABEL_NAMES) == set(_CLARABEL)
    assert from_clarabel(clarabel.SolverStatus.Solved) is SolveStatus.OPTIMAL
    assert from_clarabel(clarabel.SolverStatus.PrimalInfeasible) is SolveStatus.INFEASIBLE
    assert from_clarabel(clarabel.SolverStatus.MaxIterations) is SolveStatus.MAX_ITERATIONS
    assert from_clarabel("SomethingNew") is SolveStatus.ERROR


def test_every_cvxpy_status_is_mapped() -> None:
    for name in (cps.OPTIMAL, cps.OPTIMAL_INACCURATE, cps.INFEASIBLE, cps.INFEASIBLE_INACCURATE,
                 cps.UNBOUNDED, cps.UNBOUNDED_INACCURATE, cps.USER_LIMIT, cps.SOLVER_ERROR):
        assert name in _CVXPY
    assert from_cvxpy("optimal") is SolveStatus.OPTIMAL
    assert from_cvxpy(None) is SolveStatus.ERROR
    assert not from_cvxpy("infeasible").usable


@pytest.mark.parametrize("tau", [5.0, 0.0])
def test_setpoint_is_power_at_the_first_filtered_ct(tau: float) -> None:
    params = QPParameters(horizon=3, tau_s=tau)
    data = QPStepData(U_mps=np.array([7.0, 9.0]), ct_filtered=np.array([1.0, 1.5]),
                      ct_prev=np.ones(2), p_ref_W=np.ones(3))
    ct = np.array([[1.2, 1.3, 1.4], [1.4, 1.3, 1.2]])
    a = params.lag_a
    expected = params.kappa_P * data.U_mps**3 * (a * data.ct_filtered + (1 - a) * ct[:, 0])
    np.testing.assert_allclose(setpoints_W(params, data, ct), expected, rtol=1e-14)
    np.testing.assert_allclose(predict(params, data, ct).power_W[:, 1], expected)
