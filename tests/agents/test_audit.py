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

from agents.aggregator import Aggregator
from agents.audit import REL_TOLERANCE, AgentTrace, StepTrace, audit_step
from agents.plausibility import AUDIT_REASON
from agents.turbine_agent import TurbineAgent
from agents.verifier import VerifyResult, verify
from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.bus.codec import Limits, decode, encode
from wfdmpc.bus.endpoint import Liveness
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import AdmmIterate, Measurement, Reference, Setpoint
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.launch.role import RoleContext
from wfdmpc.qp.instance import QPParameters

N = 9
LIE_W = 1e6  # what the liar adds to its state_power_W (no power_W: the envelope passes it)
HONEST_DEVIATION_MAX = 1e-9  # an honest replay must come this close (REL_TOLERANCE = 1e-6)


def _scenario():
    return with_overrides(load_scenario("wfsim-9turb"), ["plant.turbines.rated_power_W=5e6"])


def _inprocess_trace(settings: AdmmSettings, steps: int = 3
                     ) -> tuple[QPParameters, list[StepTrace]]:
    """Real agents and coordinator over ``steps`` warm-started steps; each step's trace."""
    params = qp_parameters(_scenario())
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
def _ctx(overrides: tuple[str, ...] = ()):
    sc = with_overrides(_scenario(), list(overrides))
    return RoleContext(scenario=sc, keys=FarmKeys("t"), limits=Limits(N, sc.control.horizon),
                       bus=BusSettings(), run_dir=None, follow_launcher=False)


class Farm:
    """The aggregator and N turbine agents, every message through the codec; verification by
    the real centralized QP, its answer given to the aggregator one step late (as the worker
    process's answer arrives). ``liar``: an agent adding LIE_W to its state_power_W."""

    def __init__(self, liar: int | None = None, audit_gap_ct: float | None = None,
                 overrides: tuple[str, ...] = ()) -> None:
        self.ctx = _ctx(overrides)
        self.limits = self.ctx.limits
        self.M = self.ctx.scenario.control.horizon
        self.tasks: list = []
        self.outbox: list = []
        self.agg = Aggregator(self.ctx, self._publish, None)
        self.agg.verifier = self  # type: ignore[assignment]  # verified below, real central QP
        if audit_gap_ct is not None:
            self.agg.audit_gap_ct = audit_gap_ct
        self.agents = {i: TurbineAgent(self.ctx, i) for i in range(N)}
        self.liar = liar
        self.gone: set[int] = set()  # agents whose process has left
        self.leave_mid_step: tuple[int, int, int] | None = None  # (step, iteration, turbine)
        self.ct = np.full(N, 1.6)
        self.results: dict[int, VerifyResult] = {}
        self.solvers: dict = {}

    def submit(self, task) -> None:
        self.tasks.append(task)

    def _publish(self, key, msg) -> None:
        self.outbox.append(self._wire(msg))

    def _wire(self, msg):
        return decode(encode(msg, self.limits), self.limits)

    def _from_agent(self, i: int, msg):
        if i == self.liar and isinstance(msg, AdmmIterate) and msg.extras[0] == 1.0:
            extras = np.array(msg.extras)
            extras[-2 * self.M:-self.M] += LIE_W  # state_power_W, the wire's layout
            msg = dataclasses.replace(msg, extras=extras)
        return self._wire(msg)

    def verify_pending(self) -> None:
        for task in self.tasks:
            r = verify(qp_parameters(self.ctx.scenario), self.solvers, task)
            self.results[task.step] = r
            self.agg.on_verified(r)
        self.tasks = []

    def run_step(self, step: int) -> None:
        U = np.linspace(6.0, 9.0, N) + 0.05 * np.sin(0.7 * step + np.arange(N))
        p_ref = np.full(self.M, (0.7 + 0.02 * step) * np.sum(
            self.agents[0].params.kappa_P * U**3 * 2.0))
        pending, self.tasks = self.tasks, []
        p = self.agents[0].params
        for i in range(N):
            m = Measurement(step=step, time_s=float(step), turbine=i,
                            power_W=float(p.kappa_P * U[i]**3 * self.ct[i]),
                            thrust_N=float(p.kappa_F * U[i]**2 * self.ct[i]),
                            ct_applied=float(self.ct[i]),
                            ct_command=float(self.ct[i]), U_disk_mps=float(U[i]))
            self.agg.on_message(self._wire(m))
            if i in self.gone:
                continue
            for _key, out in self.agents[i].on_measurement(m):
                self.agg.on_message(self._from_agent(i, out))
        self.agg.on_message(Reference(step=step, time_s=float(step), p_ref_W=p_ref,
                                      p_cmd_W=0.0, f_Hz=50.0, dfdt_Hz_per_s=0.0,
                                      p_ref_now_W=0.0))
        for _ in range(2000):
            self.agg.tick(0.0)
            if not self.outbox:
                break
            msgs, self.outbox = self.outbox, []
            for b in msgs:
                if self.leave_mid_step is not None and self.leave_mid_step[:2] == (
                        b.step, b.iteration) and not b.done:
                    gone = self.leave_mid_step[2]  # its process dies before it answers b
                    self.gone.add(gone)
                    self.agg.on_liveness(Liveness(key="k", role="agent", ident=str(gone),
                                                  alive=False, t_recv_s=0.0), 0.0)
                for i in sorted(set(range(N)) - self.gone):
                    for _key, out in self.agents[i].on_broadcast(b):
                        if isinstance(out, Setpoint):
                            self.ct[i] = out.ct_command
                        else:
                            self.agg.on_message(self._from_agent(i, out))
        assert self.agg.last_done_step == step, "the step did not finish"
        # last step's verification arrives now, during this one
        self.tasks, new = pending, self.tasks
        self.verify_pending()
        self.tasks = new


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
    farm = Farm(liar=liar)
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
    farm = Farm(liar=4, overrides=("distributed.admm.max_iterations=3",))
    for step in range(3):
        farm.run_step(step)
    farm.verify_pending()
    agg = farm.agg
    assert {r["status"] for r in agg.records} == {"max_iterations"}
    assert len(agg.verify_gap_steps) >= 1
    assert agg.audited_steps == [] and agg.excluded_by_audit == [] and not agg.liars.excluded
    assert all("cut" in r["audit"] for r in agg.records if r["verify_gap"])
