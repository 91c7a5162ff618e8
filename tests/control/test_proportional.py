"""Proportional dispatch: shares of available power, within the C'_T bounds and rate limit."""

from __future__ import annotations

import numpy as np

from wfdmpc.control.base import FarmObservation
from wfdmpc.control.proportional import ProportionalController
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.qp.instance import QPParameters


def _obs(U, ct, ct_prev):
    return FarmObservation(0.0, np.asarray(U, float), np.asarray(ct, float),
                           np.asarray(ct_prev, float))


def test_shares_follow_available_power_and_sum_to_reference():
    params = QPParameters(dct_max=10.0)  # no binding rate limit
    U = np.array([8.0, 6.0, 7.0])
    ctl = ProportionalController(params, 3)
    avail = params.kappa_P * U**3 * params.ct_max
    p_ref = 0.6 * avail.sum()
    act = ctl.compute(_obs(U, [1.0] * 3, [1.0] * 3), np.full(10, p_ref))
    np.testing.assert_allclose(act.power_setpoint_W.sum(), p_ref, rtol=1e-12)
    np.testing.assert_allclose(act.power_setpoint_W / act.power_setpoint_W.sum(),
                               avail / avail.sum(), rtol=1e-12)
    np.testing.assert_allclose(act.ct_command, 0.6 * params.ct_max)


def test_commands_respect_rate_limit_and_bounds():
    params = QPParameters(dct_max=0.2, p_rated_W=5e6)
    U = np.array([9.0, 9.0])
    ctl = ProportionalController(params, 2)
    act = ctl.compute(_obs(U, [0.5, 1.9], [0.5, 1.9]), np.full(10, 1e9))
    assert np.all(act.ct_command <= params.ct_max + 1e-12)
    np.testing.assert_allclose(act.ct_command, [0.7, 2.0])
    act = ctl.compute(_obs(U, [0.5, 1.9], [0.5, 1.9]), np.full(10, 0.0))
    np.testing.assert_allclose(act.ct_command, [0.3, 1.7])


def test_setpoint_forms():
    params = QPParameters()
    U, chat, c = np.array([8.0]), np.array([1.0]), np.array([2.0])
    a = params.lag_a
    eq12 = power_setpoint_W(params, U, chat, c)
    np.testing.assert_allclose(eq12, params.kappa_P * 512 * (a + (1 - a) * 2))
    np.testing.assert_allclose(power_setpoint_W(params, U, chat, c, "command"),
                               params.kappa_P * 512 * 2)


def test_observer_feeds_the_estimator_only_its_configured_readings():
    from wfdmpc.control.observer import readings_for
    from wfdmpc.estimator import EstimatorSettings

    got = readings_for(EstimatorSettings(measurements=("power", "ct_applied")), 2e6, 3e5, 1.2, 7.0)
    assert got == {"power_W": 2e6, "ct_applied": 1.2}


def test_estimator_measurement_set_is_validated():
    import pytest

    from wfdmpc.config import ScenarioError, load_scenario, with_overrides

    s = load_scenario("wfsim-9turb")
    assert s.control.estimator_measurements == ["power", "thrust"]
    with pytest.raises(ScenarioError, match="without repeats"):
        with_overrides(s, ['control.estimator_measurements=["power", "power"]'])
    with pytest.raises(ScenarioError, match="estimator_measurements"):
        with_overrides(s, ['control.estimator_measurements=["wind"]'])
