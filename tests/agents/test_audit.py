"""The audit of a gap step: replaying each agent with its own code names the one that lied.

Unit level: a step of real agents and the real coordinator (in process) is replayed exactly by
an honest audit, and every kind of tampered report (a state, a residual scalar, a Gram entry,
the commands, the price gain) is pinned on its author alone. Aggregator level: the aggregator
and real turbine agents, through the real codec, over several steps with warm starts; an audit
forced on every step excludes nobody, and an agent inflating its state on the consensus — which
the power envelope cannot see — makes a gap, fails the audit and is excluded, after which the
steps verify again.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from farm_harness import Farm, N, Tamper, scenario

from agents.audit import REL_TOLERANCE, AgentTrace, StepTrace, audit_step
from agents.plausibility import AUDIT_REASON
from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.bus.endpoint import Liveness
from wfdmpc.bus.schema import AdmmIterate
from wfdmpc.control.params import qp_parameters
from wfdmpc.qp.instance import QPParameters

LIE_W = 1e6  # what the liar adds to its state_power_W (no power_W: the envelope passes it)
HONEST_DEVIATION_MAX = 1e-9  # an honest replay must come this close (REL_TOLERANCE = 1e-6)


def _inprocess_trace(settings: AdmmSettings, steps: int = 3
                     ) -> tuple[QPParameters, list[StepTrace]]:
    """Real agents and coordinator over ``steps`` warm-started steps; each step's trace."""
    params = qp_parameters(scenario())
    agents = [AdmmAgent(params, i, N, settings) for i in range(N)]
    coord = AdmmCoordinator(params, N, settings)
    traces = []
    for step in range(steps):
        U = np.linspace(6.0, 9.0, N) + 0.3 * step
        ctf, ctp = np.full(N, 1.6), np.full(N, 1.5 + 0.05 * step)
        p_ref = np.full(params.horizon, 0.7 * np.sum(params.kappa_P * U**3 * 2.0))
        coord.begin_step(step, p_ref)
        first = {i: agents[i].begin_step(step, U[i], ctf[i], ctp[i]) for i in range(N)}
        iterates: dict[int, dict] = {i: {} for i in range(N)}
        broadcasts = []
        b = coord.update(first)
        while not b.done:
            broadcasts.append(b)
            got = {i: agents[i].iterate(b) for i in range(N)}
            for i, it in got.items():
                iterates[i][b.iteration] = (it, agents[i].iteration_commands(b.iteration))
            b = coord.update(got)
        for a in agents:
            a.finish(b)
        traces.append(StepTrace(step=step, live=tuple(range(N)), broadcasts=tuple(broadcasts),
                                agents={i: AgentTrace(i, U[i], ctf[i], ctp[i], first[i],
                                                      iterates[i]) for i in range(N)}))
    return params, traces


@pytest.mark.parametrize("acceleration", ["anderson", "none"])
def test_an_honest_step_replays_exactly(acceleration) -> None:
    settings = AdmmSettings(acceleration=acceleration)
    params, traces = _inprocess_trace(settings)
    for trace in traces:
        assert len(trace.broadcasts) >= 3
        res = audit_step(params, settings, N, trace)
        assert res.failed == {} and res.unaudited == {}, (res.failed, res.unaudited)
        assert res.passed == tuple(range(N))
        assert res.max_honest_deviation <= HONEST_DEVIATION_MAX
        assert res.local_solves == N * len(trace.broadcasts)


def _tampered(trace: StepTrace, turbine: int, iteration: int, **change) -> StepTrace:
    a = trace.agents[turbine]
    it, ct = a.iterates[iteration]
    if "ct" in change:
        ct = change.pop("ct")(ct)
    it = dataclasses.replace(it, **{k: f(getattr(it, k)) for k, f in change.items()})
    agents = {**trace.agents, turbine: dataclasses.replace(
        a, iterates={**a.iterates, iteration: (it, ct)})}
    return dataclasses.replace(trace, agents=agents)


@pytest.mark.parametrize("field, change", [
    ("state_power_W", lambda v: v + 1e4),  # 10 kW on a ~MW state
    ("state_force_N", lambda v: v * (1 + 1e-4)),
    ("residual_sq", lambda v: 0.0),  # "I have converged"
    ("dual_sq", lambda v: v * 0.5),
    ("gram_row", lambda v: v * 1.01),
    ("price_gain", lambda v: v * 2.0),
    ("ct", lambda v: v + 0.01),
])
def test_a_tampered_report_is_pinned_on_its_author_alone(field, change) -> None:
    settings = AdmmSettings()
    params, traces = _inprocess_trace(settings, steps=2)
    trace = traces[1]
    k = 2  # early: residuals (and the Gram row, two secants long) well above the rounding
    bad = _tampered(trace, 3, k, **{field: change})
    res = audit_step(params, settings, N, bad)
    assert set(res.failed) == {3}
    f = res.failed[3]
    assert (f.field, f.iteration) == (field, k) and f.deviation > REL_TOLERANCE
    assert res.passed == tuple(i for i in range(N) if i != 3)  # its lie moved nobody's replay


def test_a_faked_start_state_changes_nothing_but_a_hidden_one_is_found() -> None:
    """A reported start state is taken as given (a warm start does not move the optimum), but
    an agent that announces one start and computes from another is contradicted."""
    settings = AdmmSettings()
    params, traces = _inprocess_trace(settings, steps=1)
    trace = traces[0]
    a = trace.agents[5]
    bad = dataclasses.replace(trace, agents={**trace.agents, 5: dataclasses.replace(
        a, start=dataclasses.replace(a.start, state_power_W=a.start.state_power_W * 1.05))})
    res = audit_step(params, settings, N, bad)
    assert set(res.failed) == {5} and res.failed[5].iteration == 0


# -- the aggregator with real turbine agents through the codec ------------------------------
def _state_liar(liar: int) -> Tamper:
    """Agent ``liar`` adds LIE_W to its state_power_W in every evaluated iterate."""
    def tamper(i: int, msg: object) -> object:
        if i == liar and isinstance(msg, AdmmIterate) and msg.extras[0] == 1.0:
            M = msg.power_W.size
            extras = np.array(msg.extras)
            extras[-2 * M:-M] += LIE_W  # state_power_W, the wire's layout
            return dataclasses.replace(msg, extras=extras)
        return msg
    return tamper


def test_an_audit_forced_on_every_honest_step_excludes_nobody() -> None:
    farm = Farm(audit_gap_ct=-1.0)  # every verified converged step is audited
    steps = 6
    for step in range(steps):
        farm.run_step(step)
        if step == 2:  # an agent leaves: the next steps run over (and audit) the live set
            farm.gone.add(7)
            farm.agg.on_liveness(Liveness(key="k", role="agent", ident="7", alive=False,
                                          t_recv_s=0.0), 0.0)
    farm.verify_pending()
    agg = farm.agg
    audited = {a["step"] for a in agg.audited_steps}
    optimal = {r["step"] for r in agg.records if r["status"] == "optimal"}
    assert audited == optimal and len(optimal) >= steps - 1, (audited, optimal)
    assert agg.excluded_by_audit == [] and agg.liars.excluded == set()
    assert sum(agg.messages_dropped.values()) == 0, agg.messages_dropped
    for a in agg.audited_steps:
        assert a["failed"] == [] and a["unaudited"] == {}
        assert a["replayed_agents"] == (N if a["step"] <= 2 else N - 1)
        assert a["max_honest_deviation"] <= HONEST_DEVIATION_MAX, str(a)
        assert a["local_solves"] > 0
    assert all(r.max_ct_gap <= 1e-3 for r in farm.results.values())


def test_a_state_liar_makes_a_gap_fails_the_audit_and_is_excluded() -> None:
    liar = 4
    farm = Farm(tamper=_state_liar(liar))
    for step in range(5):
        farm.run_step(step)
    farm.verify_pending()
    agg = farm.agg
    gap_steps = [g["step"] for g in agg.verify_gap_steps]
    assert gap_steps and gap_steps[0] == 0, gap_steps  # the lie moved the whole farm
    assert farm.results[0].max_ct_gap > 1e-2
    assert agg.messages_dropped["implausible iterate power"] == 0  # invisible to the envelope
    assert [e["turbine"] for e in agg.excluded_by_audit] == [liar]
    assert agg.excluded_by_audit[0]["field"] == "state_power_W"
    assert agg.excluded_by_audit[0]["iteration"] == 0
    assert agg.liars.excluded == {liar} and agg.liars.reasons[liar] == AUDIT_REASON
    assert [d["turbine"] for d in agg.dropped] == [liar]
    assert agg.dropped[0]["reason"] == AUDIT_REASON
    excluded_at = agg.dropped[0]["step"]
    audit = agg.audited_steps[0]
    assert audit["failed"] == [liar] and audit["replayed_agents"] == N
    assert audit["max_honest_deviation"] <= HONEST_DEVIATION_MAX
    later = [s for s in farm.results if s >= excluded_at]
    assert later, farm.results.keys()
    for s in later:  # without the liar the farm's answer is the centralized one again
        assert liar + 1 not in farm.results[s].info["live_turbines"]  # WT numbers
        assert farm.results[s].max_ct_gap <= 1e-3, (s, farm.results[s].max_ct_gap)


def test_a_step_reopened_mid_way_is_audited_over_its_second_run_and_excludes_nobody() -> None:
    """An agent dies at iteration 3 of step 1: the step starts again over the others (a
    restart broadcast, new start-of-step iterates); the audit replays the second run only."""
    farm = Farm(audit_gap_ct=-1.0)
    farm.leave_mid_step = (1, 3, 2)
    for step in range(3):
        farm.run_step(step)
    farm.verify_pending()
    agg = farm.agg
    step1 = next(r for r in agg.records if r["step"] == 1)
    assert step1["reopened"] == 1 and step1["live"] == N - 1, step1
    assert agg.dropped[0]["turbine"] == 2 and agg.dropped[0]["step"] == 1
    audited = {a["step"]: a for a in agg.audited_steps}
    assert set(audited) == {0, 1, 2}, audited
    assert audited[1]["replayed_agents"] == N - 1 and audited[1]["failed"] == []
    assert audited[1]["local_solves"] == (N - 1) * step1["iterations"]
    assert agg.excluded_by_audit == [] and agg.liars.excluded == set()
    assert all(a["max_honest_deviation"] <= HONEST_DEVIATION_MAX for a in audited.values())


def test_a_gap_on_a_step_cut_by_the_iteration_cap_is_counted_not_audited() -> None:
    """A cut step's gap is explained by the cut: no replay, nobody accused (the liar's lie
    stays unpunished here, which the converged steps of a real run do not allow)."""
    farm = Farm(tamper=_state_liar(4), overrides=("distributed.admm.max_iterations=3",))
    for step in range(3):
        farm.run_step(step)
    farm.verify_pending()
    agg = farm.agg
    assert {r["status"] for r in agg.records} == {"max_iterations"}
    assert len(agg.verify_gap_steps) >= 1
    assert agg.audited_steps == [] and agg.excluded_by_audit == [] and not agg.liars.excluded
    assert all("cut" in r["audit"] for r in agg.records if r["verify_gap"])
