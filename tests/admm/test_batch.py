"""An agent host's batch: K agents iterated as rows give each agent's own numbers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.messages import GAIN_FIELDS, SQUARED_NORM_FIELDS
from wfdmpc.admm.sequence import ClosedLoopSequence
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters, SolveStatus

TOL = 1e-11
ARRAYS = ("power_W", "mean_force_N", "state_power_W", "state_force_N")
# the fields that are differences of O(‖x‖) numbers near convergence (residuals and the
# Anderson inner products of residual differences): their rounding is relative to ‖x‖², not
# to their own size (as the aggregator's audit measures them, agents/audit.py)
DIFFERENCES = ("gram_row", "gram_rhs", "residual_sq", "dual_sq", "fixed_point_sq")


def _close(a: np.ndarray, b: np.ndarray, floor: float = 1e-12) -> bool:
    scale = max(float(np.max(np.abs(b), initial=0.0)), floor)
    return a.shape == b.shape and float(np.max(np.abs(a - b), initial=0.0)) <= TOL * scale


@pytest.mark.parametrize("over_relaxation", [1.0, 1.6])
def test_batched_agents_give_what_each_agent_gives_alone(over_relaxation: float) -> None:
    """Two copies of a 9-turbine farm over three warm-started steps: one iterated agent by
    agent, one as a batch of its agents (a host of 5 and a host of 4). The batch sees the
    lone agents' broadcasts; every row must equal its lone agent's iterate, commands and final
    state — through the Anderson memory's wrap-around (more iterations than memory) and the
    coordinator's restarts."""
    p = QPParameters(w=1e3, s=0.5, p_rated_W=5e6)
    N = 9
    settings = AdmmSettings(anderson_memory=4, max_wall_s=120.0,
                            over_relaxation=over_relaxation)
    seq = ClosedLoopSequence(p, N, seed=3)
    lone = [AdmmAgent(p, i, N, settings) for i in range(N)]
    host = [AdmmAgent(p, i, N, settings) for i in range(N)]
    coord = AdmmCoordinator(p, N, settings)
    hosts = [list(range(5)), list(range(5, 9))]
    iterations = restarts = 0
    for step in range(3):
        d = seq.data()
        coord.begin_step(step, d.p_ref_W)
        starts = {i: lone[i].begin_step(step, float(d.U_mps[i]), float(d.ct_filtered[i]),
                                        float(d.ct_prev[i])) for i in range(N)}
        for h in hosts:  # each host sets its agents' steps up in one pass
            twins = AdmmAgent.begin_steps([host[i] for i in h], [step] * len(h),
                                          d.U_mps[h].tolist(), d.ct_filtered[h].tolist(),
                                          d.ct_prev[h].tolist())
            for i, twin in zip(h, twins, strict=True):
                assert _close(twin.state_power_W, starts[i].state_power_W)
                assert _close(twin.state_force_N, starts[i].state_force_N)
                assert (twin.gain_power_W, twin.price_gain) == pytest.approx(
                    (starts[i].gain_power_W, starts[i].price_gain), rel=TOL)
                assert _close(host[i].qp.h0, lone[i].qp.h0)
                assert _close(np.concatenate(host[i].qp._daqp_bounds),
                              np.concatenate(lone[i].qp._daqp_bounds))
        batches = [AdmmAgent.batched([host[i] for i in h]) for h in hosts]
        b = coord.update(starts)
        while not b.done:
            its = {i: lone[i].iterate(b) for i in range(N)}
            for h, batch in zip(hosts, batches, strict=True):
                block = batch.iterate(b)
                for j, i in enumerate(h):
                    got = block.local_iterate(j)
                    for name in ARRAYS:
                        assert _close(getattr(got, name), getattr(its[i], name)), (i, name)
                    floor = max(host[i].admm_rho, host[i].admm_rho_m) * its[i].x_sq
                    for name in GAIN_FIELDS + SQUARED_NORM_FIELDS + DIFFERENCES[:2]:
                        want = np.asarray(getattr(its[i], name), dtype=float)
                        assert _close(np.asarray(getattr(got, name), dtype=float), want,
                                      floor if name in DIFFERENCES else 1e-300), (i, name)
                    assert _close(block.ct[j], lone[i].iteration_commands(b.iteration))
            iterations += 1
            b = coord.update(its)
        restarts += coord.stats.restarts
        assert coord.stats.status is SolveStatus.OPTIMAL
        for i in range(N):
            assert _close(host[i].finish(b), lone[i].finish(b))
        seq.advance(np.array([a.commands() for a in lone]))
    assert iterations > 3 * settings.anderson_memory  # the memory wrapped around


def test_a_host_step_start_refuses_a_bad_input_by_turbine_and_sets_nobody_up() -> None:
    """One agent's non-finite or negative speed: the whole pass is refused with the turbine
    named (the host then opens its agents one by one, so only that one drops its reading)."""
    p = QPParameters(w=1e3, s=0.5, p_rated_W=5e6)
    agents = [AdmmAgent(p, i, 4) for i in range(4)]
    for bad, why in ((float("nan"), "must be finite"), (-1.0, "out of range")):
        with pytest.raises(ValueError, match=f"turbine 2: U_mps = .*{why}"):
            AdmmAgent.begin_steps(agents, [0] * 4, [8.0, 8.0, bad, 8.0], [1.5] * 4, [1.5] * 4)
        assert all(a.step == -1 for a in agents)


def test_a_batch_takes_only_agents_of_one_fresh_step() -> None:
    p = QPParameters()
    a, b = AdmmAgent(p, 0, 2), AdmmAgent(p, 1, 2)
    with pytest.raises(ValueError, match="no fresh step"):
        AdmmAgent.batched([a, b])  # neither has set a step up
    a.begin_step(0, 8.0, 1.0, 1.0)
    b.begin_step(1, 8.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="cannot share a batch"):
        AdmmAgent.batched([a, b])
    b.begin_step(0, 8.0, 1.0, 1.0)
    AdmmAgent.batched([a, b])
    with pytest.raises(RuntimeError, match="iterated by its host's batch"):
        a.iterate(dataclasses.replace(_first_broadcast(p), step=0))


def _first_broadcast(p: QPParameters):
    coord = AdmmCoordinator(p, 1)
    coord.begin_step(0, np.full(p.horizon, 1e6))
    agent = AdmmAgent(p, 0, 1)
    return coord.update({0: agent.begin_step(0, 8.0, 1.0, 1.0)})
