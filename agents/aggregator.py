"""The aggregator: ADMM averaging, convergence, faults and verification (docs/design.md §5, §6).

Per control step: it waits for the reference and every live agent's start-of-step state, runs the
ADMM coordinator (one broadcast per iteration, O(M) numbers whatever N is) until the residuals
meet ε_abs/ε_rel or a cap hits, and hands the step's data and the agents' commands to the
verification worker, which solves the centralized QP on exactly that data in another process.

The live set: an agent whose liveliness token disappears (SIGKILL: at once; frozen: after the
lease) or that stays silent past ``iteration_timeout_s`` is dropped at once; a step in progress
ends with the best iterate so far. A dropped turbine keeps its last setpoint in the plant, and its
measured power is taken off the reference the live agents share. An agent whose token (re)appears
joins at the next step it opens.

Nothing an agent sends is taken on trust: an iterate whose claimed power the turbine's own
measurement cannot produce is dropped and counted, and an agent that keeps lying is excluded
like a dropped one, for good (:mod:`agents.plausibility`); malformed extras are dropped and
counted; control messages pass :mod:`wfdmpc.bus.control_guard`. A verified step whose
distributed answer is farther than ``VERIFY_GAP_CT`` from the centralized one is counted
(``verify_gap_steps``, with the turbine whose commands were farthest off — no evidence of who
lied: a lie on the consensus moves every honest agent). A converged gap step is then audited
(:mod:`agents.audit`): every live agent's part of it is replayed with the agents' own code from
what that agent published and what was broadcast, and an agent whose reports the replay
contradicts is excluded for good ("failed the audit"), counted (``audited_steps``,
``excluded_by_audit``) and logged. A step cut by a cap is counted only (the cut explains its
gap). The audit's material — each finished step's consumed iterates, StepData and broadcasts —
is kept until the step's verification is in, for at most ``AUDIT_KEEP_STEPS`` steps.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.audit import AgentTrace, AuditResult, StepTrace, audit_step
from agents.plausibility import (
    AUDIT_REASON,
    LIES_REASON,
    LiarBook,
    PowerEnvelope,
    RecentBounds,
    impossible_iterate,
    impossible_rows,
    rows_within,
)
from agents.setpoint_guard import hold_window_steps
from agents.verifier import Verifier, VerifyResult, VerifyTask
from wfdmpc.admm.batch import IterateBlock
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.messages import Broadcast, LocalIterate
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.admm.wire import (
    RESTART_STEP,
    blocks_from_host,
    broadcast_to_bus,
    iterate_from_bus,
)
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Liveness, Received
from wfdmpc.bus.schema import (
    STATUS_CODES,
    AdmmDone,
    AdmmIterate,
    Command,
    Control,
    HostIterates,
    Measurement,
    Reference,
    StepData,
    Verification,
)
from wfdmpc.config import Scenario
from wfdmpc.control.filter_settings import estimator_settings
from wfdmpc.control.params import qp_parameters
from wfdmpc.io.qp_steps import QPStepLog, qp_step_record
from wfdmpc.launch.plan import host_key_turbines, host_turbines, speaks_for
from wfdmpc.launch.role import (
    RoleContext,
    StopFlag,
    add_role_arguments,
    is_launcher_gone,
    role_context,
    write_role_report,
)
from wfdmpc.qp.instance import SolveStatus

POLL_S = 0.02
VERIFY_GAP_CT = 1e-2  # a verified step farther than this (C'_T) from the centralized answer
# finished steps whose iterates are kept for an audit until their verification is in: the
# verifier answers within a step or two; beyond this the oldest is dropped (and its gap, if any,
# counted as unaudited)
AUDIT_KEEP_STEPS = 4

# One agent's iterate as the aggregator holds it: the block it arrived in (a host's batch, or a
# lone agent's block of one) and its row there; LocalIterate objects are made only for an audit.
Entry = tuple[IterateBlock, int]


@dataclass
class StepState:
    """What has arrived for one control step."""

    reference: Reference | None = None
    step_data: dict[int, StepData] = field(default_factory=dict)
    measured_power_W: dict[int, float] = field(default_factory=dict)
    # iteration (−1 = start of step) -> turbine -> its iterate (block, row)
    iterates: dict[int, dict[int, Entry]] = field(default_factory=dict)
    first_seen_s: float = field(default_factory=time.monotonic)
    reopened: int = 0  # times the step was started again after an agent left mid-step
    p_ref_live_W: np.ndarray | None = None  # the reference the live agents shared
    # agents whose answers to the abandoned run may still be in flight: their evaluated
    # iterates are ignored until their new start-of-step iterate (sent after, same key) is in
    stale: set[int] = field(default_factory=set)
    # for the audit: the step's broadcasts in order (not the 'done' one) and, per iteration,
    # the live agents' iterates exactly as the coordinator consumed them
    broadcasts: list[Broadcast] = field(default_factory=list)
    consumed: dict[int, dict[int, Entry]] = field(default_factory=dict)


# In simulation a step iterates to the tolerance: the wall-time cap is set beyond any step
# (the largest the schema allows), so only the iteration cap bounds it.
NO_WALL_CAP_S = 3600.0


def coordinator_settings(scenario: Scenario) -> AdmmSettings:
    """The scenario's ADMM settings; the wall-time cap applies in real-time mode only."""
    d = scenario.distributed
    settings = AdmmSettings.of(d.admm)
    if d.real_time:
        return settings
    return AdmmSettings(**{**settings.model_dump(), "max_wall_s": NO_WALL_CAP_S})


class IterationClock:
    """Where an ADMM iteration's wall time goes, seen from the aggregator (monotonic clock,
    shared by the processes of one machine): ``round`` = broadcast k published → last answer
    to k received (bus both ways, the agents' work, their wait for a core), ``aggregator`` =
    that last answer → broadcast k+1 published (dequeue, z-update, stopping test, publish)."""

    def __init__(self) -> None:
        self.published: dict[tuple[int, int], float] = {}
        self.last_answer: dict[tuple[int, int], float] = {}
        self.round_s = self.aggregator_s = 0.0
        self.samples = 0

    def on_iterate(self, step: int, iteration: int, t_recv_s: float) -> None:
        key = (step, iteration)
        if key in self.published:
            self.last_answer[key] = max(self.last_answer.get(key, 0.0), t_recv_s)

    def on_broadcast(self, step: int, iteration: int, now: float) -> None:
        prev = (step, iteration - 1)
        if prev in self.published and prev in self.last_answer:
            self.round_s += self.last_answer[prev] - self.published[prev]
            self.aggregator_s += now - self.last_answer[prev]
            self.samples += 1
        self.published.pop(prev, None)
        self.last_answer.pop(prev, None)
        self.published[(step, iteration)] = now

    def report(self) -> dict:
        n = max(self.samples, 1)
        return {"iterations": self.samples, "round_ms": 1e3 * self.round_s / n,
                "aggregator_ms": 1e3 * self.aggregator_s / n}


class Aggregator:
    """Event-driven aggregator logic; ``publish(key, msg)`` is its only way out."""

    def __init__(self, ctx: RoleContext, publish, verifier: Verifier | None,
                 on_qp: Callable[[dict], None] | None = None,
                 log: Callable[[str], None] | None = None) -> None:
        self.ctx, self.publish, self.verifier = ctx, publish, verifier
        self.log = log or (lambda text: None)  # what a person reading the role log should see
        self.on_qp = on_qp  # gets the exact QP data of every decided step (qp_steps.jsonl)
        self.params = qp_parameters(ctx.scenario)
        self.d = ctx.scenario.distributed
        self.n = ctx.n_turbines
        self.coordinator = AdmmCoordinator(self.params, self.n,
                                           coordinator_settings(ctx.scenario))
        self.expected: set[int] = set(range(self.n))  # agents believed alive
        self.steps: dict[int, StepState] = {}
        self.active: int | None = None  # step whose ADMM is running
        self.active_live: set[int] = set()
        self.waiting_iteration = -1
        self.wait_since = 0.0
        self.step_t0 = 0.0
        self.gather_s = 0.0
        self.last_done_step = -1
        self.records: list[dict] = []
        self.dropped: list[dict] = []  # {turbine, step, reason, detection_s}
        self.rejoined: list[dict] = []
        self.skipped_steps: list[int] = []  # steps whose reference never arrived
        self.kill_seen_s: dict[int, float] = {}
        # agents whose liveliness token is gone: an iterate of theirs still in flight (sent
        # before they died, delivered after the token's deletion) must not take them back
        self.tokens_gone: set[int] = set()
        p = self.params
        self.envelope = PowerEnvelope(p.kappa_P, p.ct_min, p.ct_max)
        # over the measurements an honest estimate may still stand for (a filter lags)
        self.recent = RecentBounds(self.n, hold_window_steps(estimator_settings(ctx.scenario)))
        self.liars = LiarBook()
        # each turbine's plausible power range (W) from its last measurement (none yet: open)
        self.power_lo_W = np.full(self.n, -np.inf)
        self.power_hi_W = np.full(self.n, np.inf)
        self.messages_dropped: Counter[str] = Counter()  # reason -> count
        self.verify_gap_steps: list[dict] = []
        self.clock = IterationClock()
        # the audit of gap steps (agents.audit): the agents' own settings, the kept steps
        self.audit_gap_ct = VERIFY_GAP_CT  # converged steps beyond this gap are audited
        self.agent_settings = AdmmSettings.of(self.d.admm)
        self.kept: dict[int, tuple[tuple[int, ...], StepState]] = {}  # step -> (live, state)
        self.audited_steps: list[dict] = []
        self.excluded_by_audit: list[dict] = []
        self.gap_steps_unaudited = 0

    # -- arrivals -----------------------------------------------------------------------
    def _state(self, step: int) -> StepState | None:
        if step <= self.last_done_step:
            return None  # late message of a finished step
        return self.steps.setdefault(step, StepState())

    def on_message(self, msg: object) -> None:
        if isinstance(msg, Reference):
            if (st := self._state(msg.step)) is not None:
                st.reference = msg
        elif isinstance(msg, StepData):
            if (st := self._state(msg.step)) is not None:
                st.step_data[msg.turbine] = msg
        elif isinstance(msg, Measurement):
            # a turbine's plausible power range moves with its measurement only: once per step,
            # not once per iterate
            self.power_lo_W[msg.turbine], self.power_hi_W[msg.turbine] = self.recent.push(
                msg.turbine, *self.envelope.bounds_W(msg.U_disk_mps, msg.power_W,
                                                     msg.ct_applied))
            if (st := self._state(msg.step)) is not None:
                st.measured_power_W[msg.turbine] = msg.power_W
        elif isinstance(msg, AdmmIterate):
            if self._state(msg.step) is None:
                return
            self.on_iterate(msg.step, *iterate_from_bus(msg))

    def on_iterate(self, step: int, it: LocalIterate, ct: np.ndarray | None) -> None:
        """One agent's iterate of ``step`` (from its own key, or one its host's message could
        not put in a block)."""
        if self._state(step) is None:
            return
        if it.turbine in self.liars.excluded:
            self.messages_dropped["iterate of an excluded agent"] += 1
            return
        if impossible_iterate(it, self.agent_settings.anderson_memory) is not None:
            self.messages_dropped["impossible iterate"] += 1
            self._lied(it.turbine, "impossible iterate")
            return
        self.on_block(step, IterateBlock.of_iterates([it], [ct]))

    def on_block(self, step: int, block: IterateBlock) -> None:
        """Iterates of ``step`` as a block (a host's batch): every row is checked as an
        iterate on its own would be, the common case (every row credible, every agent
        expected and not stale) at once."""
        if (st := self._state(step)) is None:
            return
        keep = self._credible(block)
        turbines = block.turbines.tolist()
        entries = st.iterates.setdefault(block.iteration, {})
        if keep.all() and not st.stale and all(i in self.expected for i in turbines):
            entries.update((i, (block, j)) for j, i in enumerate(turbines))
            return
        for j in np.flatnonzero(keep).tolist():
            i = turbines[j]
            if i in st.stale:
                if block.evaluated:
                    continue
                st.stale.discard(i)
            if i not in self.expected:
                if block.evaluated:
                    continue
                if self.liars.out_of(i, step):  # it lied in this step: back at the next
                    self.messages_dropped["iterate of an agent sitting out its lie's step"] += 1
                    continue
                if i in self.tokens_gone:  # sent before it died, delivered after
                    self.messages_dropped["iterate of an agent whose token is gone"] += 1
                    continue
                self._rejoin(i, step)
            entries[i] = (block, j)

    def _credible(self, block: IterateBlock) -> np.ndarray:
        """Which rows to keep (bool (K,)): an iterate of an excluded agent, one no honest agent
        can send (a negative squared norm or gain, a Gram row longer than the memory: they
        would crash or poison the coordinator) or one with implausible powers (a start-of-step
        iterate carries no powers yet: zeros, not data) is dropped and counted, and the
        last two count as a lie of the row's agent."""
        t = block.turbines
        keep = np.ones(t.size, dtype=bool)
        if self.liars.excluded:
            out = np.isin(t, list(self.liars.excluded))
            self.messages_dropped["iterate of an excluded agent"] += int(out.sum())
            keep &= ~out
        impossible = impossible_rows(block, self.agent_settings.anderson_memory)
        implausible = ~rows_within(block.power_W, self.power_lo_W[t], self.power_hi_W[t]) \
            if block.evaluated else np.zeros(t.size, dtype=bool)
        for j in np.flatnonzero(keep & (impossible | implausible)).tolist():
            keep[j] = False
            why = "impossible iterate" if impossible[j] else "implausible iterate"
            self.messages_dropped[why if impossible[j] else "implausible iterate power"] += 1
            self._lied(int(t[j]), why)
        return keep

    def _lied(self, i: int, reason: str) -> None:
        """Like an agent that fell silent: out of this step at once (no wait for a timeout);
        back at its next step's start-of-step iterate, unless it has now lied in LIE_LIMIT
        steps in a row."""
        banned = self.liars.lied(i, self._current_step)
        self._drop(i, LIES_REASON if banned else reason, time.monotonic())

    def on_liveness(self, ev: Liveness, now: float) -> None:
        if ev.role != "agent":
            return
        try:
            i = int(ev.ident)
        except ValueError:
            return
        if not 0 <= i < self.n:
            return
        if ev.alive:
            self.tokens_gone.discard(i)
            return  # (re)joins when it opens a step (its start-of-step iterate arrives)
        self.tokens_gone.add(i)
        self._drop(i, "liveliness token deleted", now)

    def _rejoin(self, i: int, step: int) -> None:
        if i in self.liars.excluded:
            return
        self.expected.add(i)
        self.rejoined.append({"turbine": i, "step": step, "wall_time": time.time()})
        self.log(f"step {step}: WT{i + 1}'s agent rejoins the ADMM")

    def _drop(self, i: int, reason: str, now: float) -> None:
        if i not in self.expected:
            return
        self.expected.discard(i)
        step = self._current_step
        self.dropped.append({"turbine": i, "step": step, "reason": reason,
                             "wall_time": time.time()})
        self.log(f"step {step}: dropped turbine {i}'s agent ({reason}); "
                 f"{len(self.expected)} agents left, its power is taken off the shared reference")
        if self.active is not None and i in self.active_live:
            self._reopen(now)

    @property
    def _current_step(self) -> int:
        """The step running now, or the next one to run between steps."""
        return self.active if self.active is not None else self.last_done_step + 1

    def _running_step(self) -> int:
        """The step whose ADMM is running (only called while one is)."""
        assert self.active is not None, "no ADMM step is running"
        return self.active

    def _reopen(self, now: float) -> None:
        """An agent of the running step is gone: the step starts again over the new live set,
        so that it still ends at the optimum of the live set's QP (verified like any other)."""
        s = self._running_step()
        st = self.steps[s]
        b = Broadcast(step=s, iteration=self.waiting_iteration + 1,
                      price=np.zeros(self.coordinator.M), mean_force_N=np.zeros(self.coordinator.M),
                      mix=np.zeros(0), restart=True, done=False, select_iteration=RESTART_STEP)
        self.publish(self.ctx.keys.admm_broadcast(), broadcast_to_bus(b, self._time_s(s)))
        st.iterates.clear()
        st.broadcasts.clear()
        st.consumed.clear()
        st.stale = set(self.active_live)
        st.first_seen_s = now
        st.reopened += 1
        self.active = None  # _start opens it again once the live agents' first iterates are in

    # -- progress -------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        """Start, advance or time out the ADMM as far as what has arrived allows."""
        progressed = True
        while progressed:
            progressed = self._advance(now) if self.active is not None else self._start(now)

    def _start(self, now: float) -> bool:
        pending = sorted(s for s in self.steps if s > self.last_done_step)
        if not pending:
            return False
        s = pending[0]
        st = self.steps[s]
        if st.reference is None and any(self.steps[k].reference is not None
                                        for k in pending[1:]):
            # its reference was lost and a later step's is here: skip it (the turbines hold)
            self.skipped_steps.append(s)
            self.last_done_step = s
            del self.steps[s]
            self._announce_skip(s)
            return True
        first = st.iterates.get(-1, {})
        arrived = set(first) & self.expected
        if st.reference is None or not arrived:
            return False
        if not self.expected <= set(first):
            if now - st.first_seen_s < self.d.iteration_timeout_s:
                return False
            for i in sorted(self.expected - set(first)):
                self._drop(i, "silent at step start", now)
        live = arrived
        # Turbines outside the live set hold their setpoints; what they produce is not shared.
        others = [i for i in range(self.n) if i not in live]
        if any(i not in st.measured_power_W for i in others) \
                and now - st.first_seen_s < self.d.iteration_timeout_s:
            return False  # their measurements are still on the way
        others_W = sum(st.measured_power_W.get(i, 0.0) for i in others)
        p_ref = np.asarray(st.reference.p_ref_W, dtype=float) - others_W
        st.p_ref_live_W = p_ref
        self.coordinator.begin_step(s, p_ref, live)
        self.active, self.active_live = s, live
        self.step_t0 = now
        self.gather_s = now - st.first_seen_s  # the step's first message → its ADMM starts
        st.consumed[-1] = dict(first)
        b = self.coordinator.update_blocks(_blocks_of(first, live))
        self._send(b, now)
        return True

    def _announce_skip(self, s: int) -> None:
        """Tell the plant nobody owes it a setpoint for skipped step ``s`` (it waits for the
        step's end in simulation)."""
        self.publish(self.ctx.keys.admm_done(), AdmmDone(
            step=s, iteration=0, time_s=0.0, status=STATUS_CODES.index("error"),
            live=np.zeros(0)))

    def _advance(self, now: float) -> bool:
        s = self._running_step()
        st = self.steps[s]
        got = st.iterates.get(self.waiting_iteration, {})
        if not self.active_live <= set(got):
            if now - self.wait_since >= self.d.iteration_timeout_s:
                for i in sorted(self.active_live - set(got)):
                    self._drop(i, f"silent at iteration {self.waiting_iteration}", now)
                return True
            return False
        if odd := _odd_anderson_lengths(got, self.active_live):
            for i in odd:  # honest agents' Anderson parts have one length: the Gram size
                self.messages_dropped["impossible iterate"] += 1
                self._lied(i, "impossible iterate")
            return True
        st.consumed[self.waiting_iteration] = dict(got)  # a later duplicate must not replace it
        b = self.coordinator.update_blocks(_blocks_of(got, self.active_live))
        self._send(b, now)
        return True

    def _send(self, b, now: float) -> None:
        time_s = self._time_s(self._running_step())
        self.publish(self.ctx.keys.admm_broadcast(), broadcast_to_bus(b, time_s))
        if not b.done:
            self.steps[self._running_step()].broadcasts.append(b)
        self.clock.on_broadcast(b.step, b.iteration, time.monotonic())
        if b.done:
            self._finish(b, now, published=True)
        else:
            self.waiting_iteration, self.wait_since = b.iteration, now

    def _time_s(self, step: int) -> float:
        st = self.steps.get(step)
        return float(st.reference.time_s) if st and st.reference else 0.0

    def _finish(self, b, now: float, published: bool = False, aborted: str = "") -> None:
        s, live = self._running_step(), sorted(self.active_live)
        for i in live:  # took part to the end without a lie
            self.liars.clean(i)
        if not published:
            self.publish(self.ctx.keys.admm_broadcast(), broadcast_to_bus(b, self._time_s(s)))
        st = self.steps[s]
        stats = self.coordinator.stats
        record = {
            "step": s, "iterations": stats.iterations, "status": stats.status.value,
            "live": len(live), "live_turbines": [i + 1 for i in live],  # WT numbers
            "admm_wall_s": now - self.step_t0,
            "primal_residual": stats.primal[-1] if stats.primal else float("nan"),
            "dual_residual": stats.dual[-1] if stats.dual else float("nan"),
            "restarts": stats.restarts, "aborted": aborted, "reopened": st.reopened,
            "gather_s": self.gather_s,
        }
        # tell the plant which turbines owe it a setpoint for this step (the others hold theirs)
        self.publish(self.ctx.keys.admm_done(), AdmmDone(
            step=s, iteration=stats.iterations, time_s=self._time_s(s),
            status=STATUS_CODES.index(stats.status.value), live=np.array(live, dtype=float)))
        if self.on_qp is not None and st.reference is not None \
                and all(i in st.step_data for i in live):
            sd = [st.step_data[i] for i in live]
            self.on_qp(qp_step_record(s, live, np.array([d.U_mps for d in sd]),
                                      np.array([d.ct_filtered for d in sd]),
                                      np.array([d.ct_prev for d in sd]),
                                      np.asarray(st.p_ref_live_W, dtype=float)))
        sel = b.select_iteration
        chosen = st.iterates.get(sel, {})
        if (self.verifier is not None and sel >= 0 and all(i in chosen for i in live)
                and all(i in st.step_data for i in live) and st.reference is not None):
            sd = [st.step_data[i] for i in live]
            self.verifier.submit(VerifyTask(
                step=s, live=tuple(live), U_mps=np.array([d.U_mps for d in sd]),
                ct_filtered=np.array([d.ct_filtered for d in sd]),
                ct_prev=np.array([d.ct_prev for d in sd]),
                p_ref_W=np.asarray(st.p_ref_live_W, dtype=float),
                ct_dist=np.array([chosen[i][0].ct[chosen[i][1]] for i in live]), info=record))
            self._keep_trace(s, live, st)
        else:
            record.update(verified=False)
            self.records.append(record)
        self.active = None
        self.last_done_step = s
        for old in [k for k in self.steps if k <= s]:
            del self.steps[old]

    def _keep_trace(self, s: int, live: list[int], st: StepState) -> None:
        """Keep what an audit of step ``s`` needs until its verification is in (bounded; the
        trace itself is built only for a step that is audited)."""
        self.kept[s] = (tuple(live), st)
        while len(self.kept) > AUDIT_KEEP_STEPS:
            del self.kept[min(self.kept)]

    @staticmethod
    def _trace(s: int, live: tuple[int, ...], st: StepState) -> StepTrace:
        """Step ``s`` as the audit replays it: what each live agent published, the broadcasts."""
        first = st.consumed.get(-1, {})
        agents = {i: AgentTrace(
            turbine=i, U_mps=float(st.step_data[i].U_mps),
            ct_filtered=float(st.step_data[i].ct_filtered),
            ct_prev=float(st.step_data[i].ct_prev), start=_iterate(first[i])[0],
            iterates={k: _iterate(got[i]) for k, got in st.consumed.items()
                      if k >= 0 and i in got})
            for i in live if i in first and i in st.step_data}
        return StepTrace(step=s, live=live, agents=agents, broadcasts=tuple(st.broadcasts))

    def _audit(self, trace: StepTrace) -> dict:
        """Replay the gap step's agents; exclude every agent the replay contradicts."""
        t0 = time.perf_counter()
        res: AuditResult = audit_step(self.params, self.agent_settings, self.n, trace)
        wall_s = time.perf_counter() - t0
        out = {"step": trace.step, "replayed_agents": len(res.passed) + len(res.failed),
               "local_solves": res.local_solves, "replay_ms": 1e3 * wall_s,
               "max_honest_deviation": res.max_honest_deviation,
               "max_honest_field": res.max_honest_field,
               "failed": sorted(res.failed), "unaudited": {str(i): why for i, why
                                                           in res.unaudited.items()}}
        self.audited_steps.append(out)
        self.log(f"step {trace.step}: audit replayed {out['replayed_agents']} agents "
                 f"({res.local_solves} local solves, {out['replay_ms']:.1f} ms); "
                 f"failed: {[i + 1 for i in sorted(res.failed)] or 'none'} (WT numbers)")
        for i, f in sorted(res.failed.items()):
            if not self.liars.exclude(i, AUDIT_REASON):
                continue  # excluded already (an earlier audit, or its implausible powers)
            self.excluded_by_audit.append({
                "turbine": i, "step": trace.step, "iteration": f.iteration, "field": f.field,
                "deviation": f.deviation, "reported": f.reported, "replayed": f.replayed})
            self.log(f"step {trace.step}: WT{i + 1}'s agent {AUDIT_REASON}: its {f.field} of "
                     f"iteration {f.iteration} is {f.reported:.6g}, its replay "
                     f"{f.replayed:.6g} (deviation {f.deviation:.3g}); excluded for good")
            self._drop(i, AUDIT_REASON, time.monotonic())
        for i, why in sorted(res.unaudited.items()):
            self.log(f"step {trace.step}: WT{i + 1}'s agent not audited: {why}")
        return out

    def on_verified(self, r: VerifyResult) -> Verification:
        rec = {**r.info, "verified": True, "max_ct_gap": r.max_ct_gap,
               "rel_objective_gap": r.rel_objective_gap, "objective_dist": r.objective_dist,
               "objective_cent": r.objective_cent, "central_wall_s": r.central_wall_s,
               "central_status": r.status}
        self.records.append(rec)
        rec["verify_gap"] = bool(np.isfinite(r.max_ct_gap) and r.max_ct_gap > VERIFY_GAP_CT)
        if rec["verify_gap"]:
            self.verify_gap_steps.append({"step": r.step, "max_ct_gap": r.max_ct_gap,
                                          "farthest_turbine": r.farthest_turbine})
        kept = self.kept.pop(r.step, None)
        if np.isfinite(r.max_ct_gap) and r.max_ct_gap > self.audit_gap_ct:
            if rec["status"] != SolveStatus.OPTIMAL.value:
                rec["audit"] = "not audited: the step was cut, the cut explains its gap"
            elif kept is None:
                rec["audit"] = "not audited: its iterates were no longer kept"
                self.gap_steps_unaudited += 1
            else:
                audit = self._audit(self._trace(r.step, *kept))
                rec["audit"] = {k: audit[k] for k in ("failed", "local_solves", "replay_ms",
                                                      "max_honest_deviation")}
        return Verification(
            step=r.step, iteration=int(rec["iterations"]), time_s=0.0,
            converged=rec["status"] == SolveStatus.OPTIMAL.value,
            primal_residual=_finite(rec["primal_residual"]),
            dual_residual=_finite(rec["dual_residual"]),
            max_ct_gap=min(_finite(r.max_ct_gap), 20.0),
            rel_objective_gap=float(np.clip(_finite(r.rel_objective_gap), -1e6, 1e6)),
            admm_wall_s=rec["admm_wall_s"], central_wall_s=r.central_wall_s)


class HostBatches:
    """Opens agent hosts' batched iterates: a host may speak only for its own turbines (the
    packing every role derives from the scenario file; the router's ACL guards the key)."""

    def __init__(self, ctx: RoleContext) -> None:
        self.turbines = host_turbines(ctx.scenario)
        self.horizon = ctx.scenario.control.horizon

    def blocks(self, msg: HostIterates
               ) -> tuple[list[IterateBlock], list[tuple[LocalIterate, np.ndarray | None]]]:
        """The host's iterates as blocks, and any that fit no block (Anderson parts of two
        lengths: no honest agent's, to be dropped as such); ValueError if the message does
        not fit together or speaks for turbines not the host's own."""
        own = self.turbines.get(msg.turbine)
        if own is None:
            raise ValueError(f"host {msg.turbine} is not a host of this deployment")
        blocks, odd = blocks_from_host(msg, self.horizon)
        turbines = [t for b in blocks for t in b.turbines.tolist()] + [it.turbine for it, _ in odd]
        if stray := sorted(set(turbines) - own):
            raise ValueError(f"host {msg.turbine} sent iterates of turbines {stray[:5]}, which "
                             "are not its own")
        return blocks, odd


def _odd_anderson_lengths(got: dict[int, Entry], live: set[int]) -> list[int]:
    """Turbines whose Anderson parts are not as long as most agents' (of one iteration)."""
    size = {i: got[i][0].gram_row.shape[1] for i in live}
    lengths = Counter(size.values())
    if len(lengths) <= 1:
        return []
    common = lengths.most_common(1)[0][0]
    return sorted(i for i in live if size[i] != common)


def _blocks_of(got: dict[int, Entry], live: set[int]) -> list[IterateBlock]:
    """The live agents' iterates as the blocks they came in (a block whose rows are all live
    as it is, else the live rows of it)."""
    rows: dict[int, tuple[IterateBlock, list[int]]] = {}
    for i in live:
        block, j = got[i]
        rows.setdefault(id(block), (block, []))[1].append(j)
    return [block if len(js) == len(block) else block.rows(np.array(sorted(js)))
            for block, js in rows.values()]


def _iterate(entry: Entry) -> tuple[LocalIterate, np.ndarray | None]:
    """An entry as the agent's LocalIterate and its commands (None at the start of a step)."""
    block, j = entry
    return block.local_iterate(j), block.commands(j)


def _finite(x: float) -> float:
    return float(x) if np.isfinite(x) else 0.0


def run_aggregator(ctx: RoleContext) -> int:
    stop = StopFlag()
    keys = ctx.keys
    out_path = Path(ctx.run_dir) / "verification.jsonl" if ctx.run_dir else None
    log = open(out_path, "a") if out_path else None
    verifier = Verifier(qp_parameters(ctx.scenario)) if ctx.scenario.distributed.verify else None
    qp_log = QPStepLog(Path(ctx.run_dir)) if ctx.run_dir else None
    try:
        with ctx.endpoint("aggregator", 0) as bus:
            agg = Aggregator(ctx, bus.publish, verifier,
                             None if qp_log is None else qp_log.append,
                             log=lambda text: print(f"aggregator: {text}", flush=True))
            hosts = HostBatches(ctx)
            step_data_keys = host_key_turbines(ctx.scenario, keys.host_step_data)

            def flush(results: list[VerifyResult]) -> None:
                for r in results:
                    msg = agg.on_verified(r)
                    bus.publish(keys.verification(), msg)
            guard = ControlGuard(keys, ctx.scenario.controlled_steps, ctx.scenario.plant.time.h)
            for sel, kind in keys.subscriptions("aggregator"):
                bus.subscribe(sel, kind)
            bus.announce()
            print(f"aggregator: on the bus as farm '{keys.farm}'; ADMM over {agg.n} agents, "
                  f"verification against the centralized QP "
                  f"{'on' if verifier is not None else 'off'}", flush=True)
            written = 0
            while not stop:
                event = bus.recv(timeout_s=POLL_S)
                now = time.monotonic()
                for ev in [event, *bus.drain()] if event is not None else []:
                    if is_launcher_gone(ev, ctx):
                        stop.set()
                    elif isinstance(ev, Liveness) and not stop:
                        agg.on_liveness(ev, now)
                    elif isinstance(ev, Received):
                        m = ev.message
                        if isinstance(m, AdmmIterate):
                            agg.clock.on_iterate(m.step, m.iteration, ev.t_recv_s)
                        if isinstance(m, HostIterates):
                            agg.clock.on_iterate(m.step, m.iteration, ev.t_recv_s)
                            try:
                                blocks, odd = hosts.blocks(m)
                            except ValueError as exc:  # a batch that does not fit: drop it
                                blocks, odd = [], []
                                agg.messages_dropped["bad host batch"] += 1
                                print(f"aggregator: dropped HostIterates: {exc}", flush=True)
                            for block in blocks:
                                agg.on_block(m.step, block)
                            for it, ct in odd:
                                agg.on_iterate(m.step, it, ct)
                        elif isinstance(m, Control):
                            if guard.admit(ev.key, m) and m.command is Command.STOP:
                                stop.set()  # the run is over: agents leaving now are not faults
                        elif isinstance(m, StepData) \
                                and not speaks_for(step_data_keys, ev.key, m.turbine):
                            # a host speaks for its own turbines only (the ACL guards the key,
                            # not the rows of the one message)
                            agg.messages_dropped["step data not the host's own"] += 1
                        else:
                            try:
                                agg.on_message(m)
                            except ValueError as exc:  # malformed ADMM extras: count and drop
                                agg.messages_dropped[f"{type(m).__name__}: malformed"] += 1
                                print(f"aggregator: dropped {type(m).__name__}: {exc}",
                                      flush=True)
                agg.tick(time.monotonic())
                if verifier is not None:
                    flush(verifier.results())
                written = _append(log, agg.records, written)
            if verifier is not None:
                flush(verifier.close())
                verifier = None
            _append(log, agg.records, written)
            write_role_report(ctx, "aggregator", bus.counters(), dropped=agg.dropped,
                              rejoined=agg.rejoined, steps=len(agg.records),
                              skipped_steps=agg.skipped_steps,
                              iteration_timing=agg.clock.report(),
                              messages_dropped=sum(agg.messages_dropped.values()),
                              messages_dropped_by_reason=dict(agg.messages_dropped),
                              excluded_liars=sorted(agg.liars.excluded),
                              verify_gap_steps=agg.verify_gap_steps,
                              audited_steps=agg.audited_steps,
                              excluded_by_audit=agg.excluded_by_audit,
                              gap_steps_unaudited=agg.gap_steps_unaudited, **guard.report())
    finally:
        if verifier is not None:
            verifier.close(drain_s=0.0)
        if log is not None:
            log.close()
        if qp_log is not None:
            qp_log.close()
    return 0


def _append(log, records: list[dict], written: int) -> int:
    """Append new records to the JSON-lines file (flushed: a killed run keeps them)."""
    if log is None:
        return len(records)
    for rec in records[written:]:
        log.write(json.dumps(rec, allow_nan=True) + "\n")
    log.flush()
    return len(records)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("aggregator", help="run the ADMM aggregator and verifier on the bus")
    add_role_arguments(p)
    p.set_defaults(func=lambda args: run_aggregator(role_context(args)))
