"""An agent host opens its agents' steps together (one set-up pass over their local QPs): what
it announces is what each agent alone announces, and a reading that does not fit one agent
drops that agent's step only. The host runs on a real Zenoh session (alone on loopback)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from agents.agent_host import AgentHost
from agents.turbine_agent import TurbineAgent
from wfdmpc.admm.messages import Broadcast
from wfdmpc.admm.wire import broadcast_to_bus
from wfdmpc.bus.codec import Limits
from wfdmpc.bus.endpoint import Endpoint
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import AdmmIterate, Measurement, Setpoint, StepData
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.launch.role import RoleContext

TURBINES = [0, 1, 2, 3]


def _ctx() -> RoleContext:
    sc = with_overrides(load_scenario("wfsim-9turb"), ["run.warmup_s=0.0"])
    return RoleContext(scenario=sc, keys=FarmKeys("test-host"),
                       limits=Limits(9, sc.control.horizon), bus=BusSettings(), run_dir=None,
                       follow_launcher=False)


def _readings(ctx: RoleContext, step: int) -> list[Measurement]:
    p = qp_parameters(ctx.scenario)
    out = []
    for i in TURBINES:
        U, ct = 6.5 + 0.7 * i + 0.05 * np.sin(step + i), 1.4 + 0.05 * i
        out.append(Measurement(step=step, time_s=float(step), turbine=i,
                               power_W=float(p.kappa_P * U**3 * ct),
                               thrust_N=float(p.kappa_F * U**2 * ct), ct_applied=ct,
                               ct_command=ct, U_disk_mps=float(U), ct_held=ct))
    return out


@contextmanager
def _host(ctx: RoleContext) -> Iterator[AgentHost]:
    """A host of TURBINES on a real Zenoh session (alone on loopback), its agents announced."""
    with Endpoint(BusSettings.hub(free_loopback_port()), ctx.keys, "host", 0, ctx.limits,
                  announce=False) as bus:
        host = AgentHost(ctx, bus, TURBINES, 0)
        for hosted in host.agents.values():
            hosted.announce()
        yield host


def _by_turbine(out: list[tuple[str, object]], kind: type) -> dict[int, object]:
    return {m.turbine: m for _, m in out if isinstance(m, kind)}  # type: ignore[attr-defined]


def test_a_host_opens_its_agents_steps_as_each_agent_alone_and_drops_only_a_bad_reading(
        ) -> None:
    ctx = _ctx()
    lone = {i: TurbineAgent(ctx, i) for i in TURBINES}
    with _host(ctx) as host:
        for step in range(3):
            readings = _readings(ctx, step)
            if step == 2:  # turbine 2's power sensor gives NaN: its filter refuses the reading
                readings[2] = Measurement(**{**readings[2].__dict__, "power_W": float("nan")})
            want: list[tuple[str, object]] = []
            for m in readings:
                if np.isfinite(m.power_W):
                    want += lone[m.turbine].on_measurement(m)
            for m in readings:
                host.on_message(m)
            assert host.outbox == []  # filtered, waiting to be opened together
            host.open_pending()
            got, host.outbox = host.outbox, []
            opened = sorted(_by_turbine(got, StepData))
            assert opened == (TURBINES if step < 2 else [0, 1, 3])
            for kind in (StepData, AdmmIterate):
                g, w = _by_turbine(got, kind), _by_turbine(want, kind)
                assert sorted(g) == sorted(w)
                for i in g:
                    a, b = g[i], w[i]
                    for name, value in a.__dict__.items():
                        if isinstance(value, np.ndarray):
                            np.testing.assert_allclose(value, getattr(b, name), rtol=1e-12,
                                                       atol=0.0, err_msg=f"{kind} {i} {name}")
                        else:
                            assert value == getattr(b, name), (kind, i, name)
        assert [h.errors for h in host.agents.values()] == [0, 0, 1, 0]


def test_a_host_ends_its_agents_step_as_each_agent_alone() -> None:
    """The step's final broadcast: the host takes every agent's own command and their power
    setpoints in one pass; each setpoint is the one the agent alone sends. A frozen agent and
    one outside the step send none."""
    ctx = _ctx()
    M = ctx.scenario.control.horizon
    lone = {i: TurbineAgent(ctx, i) for i in TURBINES}
    with _host(ctx) as host:
        readings = _readings(ctx, 0)
        for m in readings[:3]:  # turbine 3 is not in this step (its reading never came)
            lone[m.turbine].on_measurement(m)
            host.on_message(m)
        host.open_pending()
        host.agents[1].frozen = True
        sent: list[tuple[str, object]] = []
        for b in (Broadcast(step=0, iteration=0, price=np.full(M, 2.0e-7),
                            mean_force_N=np.full(M, 4.0e5), mix=np.zeros(0), restart=False,
                            done=False, select_iteration=-1),
                  Broadcast(step=0, iteration=1, price=np.zeros(M), mean_force_N=np.zeros(M),
                            mix=np.zeros(0), restart=False, done=True, select_iteration=0)):
            msg = broadcast_to_bus(b, 0.0)
            want = [out for i in (0, 2) for out in lone[i].on_broadcast(msg)]
            host.outbox.clear()
            host.on_message(msg)
            sent = host.outbox
        got, w = _by_turbine(sent, Setpoint), _by_turbine(want, Setpoint)
        assert sorted(got) == sorted(w) == [0, 2]
        for i in got:  # (the batch's stacked arithmetic: equal up to rounding)
            assert got[i].power_setpoint_W == pytest.approx(w[i].power_setpoint_W, rel=1e-12)
            assert got[i].ct_command == pytest.approx(w[i].ct_command, rel=1e-12)
            assert host.agents[i].agent.ct_prev == got[i].ct_command
            assert host.agents[i].agent.step is None and host.agents[i].agent.steps_done == 1
        assert host.agents[1].agent.steps_done == 0 and host.agents[1].agent.step == 0
