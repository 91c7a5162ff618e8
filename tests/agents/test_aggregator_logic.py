"""Aggregator and turbine agents driven in one process through the real codec (no Zenoh).

The distributed answer must equal the centralized QP on the agents' data; a dropped agent ends
the step in flight and the next step runs over the live set with its power off the reference.
"""

from __future__ import annotations

import numpy as np
from farm_harness import Farm, N

from agents.verifier import verify
from wfdmpc.bus.codec import decode, encode
from wfdmpc.bus.endpoint import Liveness
from wfdmpc.bus.schema import Measurement

# the plant's readings of turbine i: fixed, so that a dropped turbine's share is known
POWER_W = 2e6 + 1e5 * np.arange(N)


def _farm_and_data() -> tuple[Farm, np.ndarray, np.ndarray]:
    h = Farm()
    U = np.linspace(6.0, 9.0, N)
    p_ref = np.full(10, 0.7 * np.sum(h.agents[0].params.kappa_P * U**3 * 2.0))
    return h, U, p_ref


def test_distributed_equals_centralized_on_agents_data():
    h, U, p_ref = _farm_and_data()
    h.run_step(0, U, p_ref, POWER_W)
    assert len(h.tasks) == 1 and len(h.setpoints) == N
    task = h.tasks[0]
    res = verify(h.agents[0].params, {}, task)
    assert res.max_ct_gap <= 1e-3 and abs(res.rel_objective_gap) <= 1e-4
    assert task.info["status"] == "optimal"
    for i, sp in h.setpoints.items():
        assert sp.ct_command == task.ct_dist[list(task.live).index(i)][0]


def test_dropped_agent_ends_step_and_next_step_runs_on_live_set():
    h, U, p_ref = _farm_and_data()
    h.run_step(0, U, p_ref, POWER_W)
    h.gone.add(4)
    h.agg.on_liveness(Liveness(key="k", role="agent", ident="4", alive=False, t_recv_s=0.0), 0.0)
    assert 4 not in h.agg.expected and h.agg.dropped[0]["turbine"] == 4
    h.setpoints.clear()
    h.run_step(1, U, p_ref, POWER_W)
    task = h.tasks[-1]
    assert task.step == 1 and 4 not in task.live and set(h.setpoints) == set(range(N)) - {4}
    # the excluded turbine's measured power (2e6 + 4e5 W) is not the live agents' to make
    np.testing.assert_allclose(task.p_ref_W, p_ref - (2e6 + 1e5 * 4))
    res = verify(h.agents[0].params, {}, task)
    assert res.max_ct_gap <= 1e-3


def test_an_iterate_in_flight_from_a_dead_agent_does_not_take_it_back():
    """A killed agent's start-of-step iterate, sent before it died and delivered after its
    token's deletion, made the aggregator take it back and drop it again a timeout later
    (two drops for one kill, and a step waiting on a dead agent)."""
    h, U, p_ref = _farm_and_data()
    h.run_step(0, U, p_ref, POWER_W)
    m = Measurement(step=1, time_s=1.0, turbine=4, power_W=2.4e6, thrust_N=3.4e5,
                    ct_applied=1.6, ct_command=1.6, U_disk_mps=float(U[4]), ct_held=1.6)
    in_flight = h.agents[4].on_measurement(m)  # its last words: step data, start-of-step iterate
    h.gone.add(4)
    h.agg.on_liveness(Liveness(key="k", role="agent", ident="4", alive=False, t_recv_s=0.0), 0.0)
    for _key, msg in in_flight:
        h.agg.on_message(decode(encode(msg, h.ctx.limits), h.ctx.limits))
    h.run_step(1, U, p_ref, POWER_W)
    assert [d["turbine"] for d in h.agg.dropped] == [4]
    assert h.agg.messages_dropped["iterate of an agent whose token is gone"] == 1
    task = h.tasks[-1]
    assert task.step == 1 and 4 not in task.live
