"""The turbine agent's logic on its own messages (no bus): its filter after missed steps."""

from __future__ import annotations

import pytest

from agents.turbine_agent import TurbineAgent
from wfdmpc.bus.codec import Limits
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import Measurement, StepData
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.launch.role import RoleContext


def _agent() -> tuple[TurbineAgent, float, float]:
    sc = with_overrides(load_scenario("wfsim-9turb"), ["run.warmup_s=0.0"])
    ctx = RoleContext(scenario=sc, keys=FarmKeys("test"), limits=Limits(9, sc.control.horizon),
                      bus=BusSettings(), run_dir=None, follow_launcher=False)
    p = qp_parameters(sc)
    return TurbineAgent(ctx, 4), p.kappa_P, p.kappa_F


def _reading(step: int, U: float, kP: float, kF: float, ct: float = 1.5) -> Measurement:
    return Measurement(step=step, time_s=float(step), turbine=4, power_W=kP * U**3 * ct,
                       thrust_N=kF * U**2 * ct, ct_applied=ct, ct_command=ct, U_disk_mps=U,
                       ct_held=ct)


def _estimate(out: list) -> float:
    return next(m for _, m in out if isinstance(m, StepData)).U_mps


def test_a_filter_that_missed_steps_starts_again_from_the_reading() -> None:
    """A thawed or stalled agent's filter still holds the flow of many steps ago: in the soak
    such agents planned from stale speeds and were excluded as liars. After missed steps the
    agent starts its filter again from the new reading (counted)."""
    agent, kP, kF = _agent()
    for t in range(20):
        agent.on_measurement(_reading(t, 8.0, kP, kF))
    assert agent.filter_restarts == 0
    out = agent.on_measurement(_reading(40, 5.0, kP, kF))  # 19 steps frozen, the wind fell
    assert agent.filter_restarts == 1
    assert _estimate(out) == pytest.approx(5.0, abs=0.3)


def test_consecutive_steps_keep_the_filter() -> None:
    agent, kP, kF = _agent()
    for t in range(20):
        agent.on_measurement(_reading(t, 8.0, kP, kF))
    out = agent.on_measurement(_reading(20, 7.5, kP, kF))
    assert agent.filter_restarts == 0
    assert _estimate(out) == pytest.approx(7.5, abs=0.3)
