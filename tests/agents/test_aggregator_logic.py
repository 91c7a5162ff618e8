"""Aggregator and turbine agents driven in one process through the real codec (no Zenoh).

The distributed answer must equal the centralized QP on the agents' data; a dropped agent ends
the step in flight and the next step runs over the live set with its power off the reference.
"""

from __future__ import annotations

import numpy as np

from agents.aggregator import Aggregator
from agents.turbine_agent import TurbineAgent
from agents.verifier import verify
from wfdmpc.bus.codec import Limits, decode, encode
from wfdmpc.bus.endpoint import Liveness
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import Measurement, Reference, Setpoint
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.role import RoleContext


def _ctx():
    sc = with_overrides(load_scenario("wfsim-9turb"), ["plant.turbines.rated_power_W=5e6"])
    return RoleContext(scenario=sc, keys=FarmKeys("t"), limits=Limits(9, sc.control.horizon),
                       bus=BusSettings(), run_dir=None, follow_launcher=False)


class Harness:
    """Routes published messages between the aggregator and the agents (through the codec)."""

    def __init__(self):
        self.ctx = _ctx()
        self.tasks = []
        self.outbox: list = []
        self.agg = Aggregator(self.ctx, self._publish, None)
        self.agg.verifier = self  # capture verification tasks instead of a worker process
        self.agents = {i: TurbineAgent(self.ctx, i) for i in range(9)}
        self.setpoints: dict[int, Setpoint] = {}

    def submit(self, task):
        self.tasks.append(task)

    def _publish(self, key, msg):
        self.outbox.append(decode(encode(msg, self.ctx.limits), self.ctx.limits))

    def run_step(self, step, U, ct, p_ref, alive):
        for i in range(9):  # the plant measures every turbine; only live agents answer
            m = Measurement(step=step, time_s=float(step), turbine=i,
                            power_W=float(2e6 + 1e5 * i), thrust_N=float(3e5 + 1e4 * i),
                            ct_applied=float(ct[i]), ct_command=float(ct[i]),
                            U_disk_mps=float(U[i]), ct_held=float(ct[i]))
            self.agg.on_message(m)
            if i not in alive:
                continue
            for out in self.agents[i].on_measurement(m):
                self.agg.on_message(decode(encode(out[1], self.ctx.limits), self.ctx.limits))
        self.agg.on_message(Reference(step=step, time_s=float(step), p_ref_W=p_ref, p_cmd_W=0.0,
                                      f_Hz=50.0, dfdt_Hz_per_s=0.0, p_ref_now_W=0.0))
        for _ in range(400):
            self.agg.tick(0.0)
            if not self.outbox:
                break
            msgs, self.outbox = self.outbox, []
            for b in msgs:
                for i in alive:
                    for _key, out in self.agents[i].on_broadcast(b):
                        out = decode(encode(out, self.ctx.limits), self.ctx.limits)
                        if isinstance(out, Setpoint):
                            self.setpoints[i] = out
                        else:
                            self.agg.on_message(out)


def test_distributed_equals_centralized_on_agents_data():
    h = Harness()
    U = np.linspace(6.0, 9.0, 9)
    ct = np.full(9, 1.6)
    p_ref = np.full(10, 0.7 * np.sum(h.agents[0].params.kappa_P * U**3 * 2.0))
    h.run_step(0, U, ct, p_ref, range(9))
    assert len(h.tasks) == 1 and len(h.setpoints) == 9
    task = h.tasks[0]
    res = verify(h.agents[0].params, {}, task)
    assert res.max_ct_gap <= 1e-3 and abs(res.rel_objective_gap) <= 1e-4
    assert task.info["status"] == "optimal"
    for i, sp in h.setpoints.items():
        assert sp.ct_command == task.ct_dist[list(task.live).index(i)][0]


def test_dropped_agent_ends_step_and_next_step_runs_on_live_set():
    h = Harness()
    U = np.linspace(6.0, 9.0, 9)
    ct = np.full(9, 1.6)
    p_ref = np.full(10, 0.7 * np.sum(h.agents[0].params.kappa_P * U**3 * 2.0))
    h.run_step(0, U, ct, p_ref, range(9))
    h.agg.on_liveness(Liveness(key="k", role="agent", ident="4", alive=False, t_recv_s=0.0), 0.0)
    assert 4 not in h.agg.expected and h.agg.dropped[0]["turbine"] == 4
    h.setpoints.clear()
    alive = [i for i in range(9) if i != 4]
    h.run_step(1, U, ct, p_ref, alive)
    task = h.tasks[-1]
    assert task.step == 1 and 4 not in task.live and set(h.setpoints) == set(alive)
    # the excluded turbine's measured power (2e6 + 4e5 W) is not the live agents' to make
    np.testing.assert_allclose(task.p_ref_W, p_ref - (2e6 + 1e5 * 4))
    res = verify(h.agents[0].params, {}, task)
    assert res.max_ct_gap <= 1e-3


def test_an_iterate_in_flight_from_a_dead_agent_does_not_take_it_back():
    """A killed agent's start-of-step iterate, sent before it died and delivered after its
    token's deletion, made the aggregator take it back and drop it again a timeout later
    (two drops for one kill, and a step waiting on a dead agent)."""
    h = Harness()
    U = np.linspace(6.0, 9.0, 9)
    ct = np.full(9, 1.6)
    p_ref = np.full(10, 0.7 * np.sum(h.agents[0].params.kappa_P * U**3 * 2.0))
    h.run_step(0, U, ct, p_ref, range(9))
    m = Measurement(step=1, time_s=1.0, turbine=4, power_W=2.4e6, thrust_N=3.4e5,
                    ct_applied=1.6, ct_command=1.6, U_disk_mps=float(U[4]), ct_held=1.6)
    in_flight = h.agents[4].on_measurement(m)  # its last words: step data, start-of-step iterate
    h.agg.on_liveness(Liveness(key="k", role="agent", ident="4", alive=False, t_recv_s=0.0), 0.0)
    for _key, msg in in_flight:
        h.agg.on_message(decode(encode(msg, h.ctx.limits), h.ctx.limits))
    alive = [i for i in range(9) if i != 4]
    h.run_step(1, U, ct, p_ref, alive)
    assert [d["turbine"] for d in h.agg.dropped] == [4]
    assert h.agg.messages_dropped["iterate of an agent whose token is gone"] == 1
    task = h.tasks[-1]
    assert task.step == 1 and 4 not in task.live
