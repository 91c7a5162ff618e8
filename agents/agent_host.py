"""Agent hosts: one OS process that runs many whole turbine agents (issue 10).

``wfdmpc agent --turbine 7`` runs one agent (a real farm: one controller per turbine);
``wfdmpc agent --turbines 0-31 --host 0`` runs 32 of them in one process. Either way every
agent is a whole :class:`~agents.turbine_agent.TurbineAgent` — its own Kalman filter, ADMM
state and Anderson memory — with its own liveliness token ``alive/agent/<i>`` and its own
keys (it publishes only on turbine i's keys). What the agents of a host share is the Zenoh
session and the process: one decode of each ADMM broadcast, one wake-up per broadcast for all
of them instead of one per agent, and one pass of numpy over all of them per ADMM iteration:
a host iterates its agents of a step as the rows of one :class:`~wfdmpc.admm.batch.AgentBatch`
(each row is that agent's own state and solver; measured: see ``docs/architecture.md``, "Agent
hosts").

A host started by the launcher with ``--commands-stdin`` reads one command per line on stdin:

    kill T      agent T leaves: its token is withdrawn, its state dropped (the others go on)
    freeze T    agent T stops answering, its token stays (the aggregator's timeout catches it)
    thaw T      agent T answers again
    restart T   a fresh agent T (new filter, cold ADMM state) joins and announces itself

End of stdin means the launcher is gone: the host leaves (a second line besides the launcher's
liveliness token and the parent-death signal).
"""

from __future__ import annotations

import argparse
import re
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.turbine_agent import TurbineAgent, setpoints_W
from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.batch import AgentBatch, IterateBlock
from wfdmpc.admm.messages import Broadcast
from wfdmpc.admm.wire import block_to_host, broadcast_from_bus, pack_iterates
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import BusCounters, Endpoint, Received
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import (
    AdmmBroadcast,
    AdmmIterate,
    Command,
    Control,
    HostSetpoints,
    HostStepData,
    Measurement,
    RowBlock,
    Setpoint,
    StepData,
)
from wfdmpc.config.base import UsageError
from wfdmpc.launch.role import (
    RoleContext,
    StopFlag,
    add_role_arguments,
    agent_role_name,
    is_launcher_gone,
    peak_rss_MB,
    pss_MB,
    role_context,
    turbine_index,
    write_role_report,
)

POLL_S = 0.5
# the per-turbine kinds a host sends of a step as one RowBlock, and that block's key
HOST_BLOCKS: dict[type, tuple[type[RowBlock], Callable[[FarmKeys, int], str]]] = {
    Setpoint: (HostSetpoints, FarmKeys.host_setpoints),
    StepData: (HostStepData, FarmKeys.host_step_data),
}
HOST_COMMANDS = ("kill", "freeze", "thaw", "restart")
_RANGE = re.compile(r"(\d+)(?:-(\d+))?")


@dataclass(frozen=True)
class HostCommand:
    """A fault-injection command for one agent of this host (from the launcher's pipe)."""

    action: str
    turbine: int


@dataclass(frozen=True)
class StdinClosed:
    """The launcher's end of the command pipe closed: the launcher is gone."""


def parse_turbines(text: str, n_turbines: int) -> list[int]:
    """``"1-32"``, ``"3"`` or ``"1-4,9,11-12"`` (turbine numbers, WT1 = 1) → sorted 0-based
    turbine indices; errors name the range."""
    out: set[int] = set()
    for part in text.split(","):
        m = _RANGE.fullmatch(part.strip())
        if m is None:
            raise ValueError(f"--turbines {text!r}: expected ranges like 1-32 or 1-4,9")
        lo = int(m[1])
        hi = int(m[2]) if m[2] is not None else lo
        if not 1 <= lo <= hi <= n_turbines:
            raise ValueError(f"--turbines {text!r}: {part.strip()} is out of range "
                             f"(allowed: 1..{n_turbines}, WT1 = 1, low ≤ high)")
        out.update(range(lo - 1, hi))
    return sorted(out)


def parse_command(line: str, turbines: set[int]) -> HostCommand:
    """One stdin line (``ACTION TURBINE``) → command; ValueError names what is wrong."""
    parts = line.split()
    if len(parts) != 2 or parts[0] not in HOST_COMMANDS or not parts[1].isdigit():
        raise ValueError(f"host command {line.strip()!r}: expected ACTION TURBINE with ACTION "
                         f"in {', '.join(HOST_COMMANDS)}")
    t = int(parts[1])
    if t not in turbines:
        raise ValueError(f"host command {line.strip()!r}: turbine {t} is not on this host "
                         f"(allowed: {min(turbines)}..{max(turbines)})")
    return HostCommand(parts[0], t)


class HostedAgent:
    """One agent inside a host: the agent's logic plus its token and its fault state."""

    def __init__(self, ctx: RoleContext, bus: Endpoint, turbine: int) -> None:
        self.ctx, self.bus, self.turbine = ctx, bus, turbine
        self.agent = TurbineAgent(ctx, turbine)
        self.frozen = False
        self.errors = 0
        self.token: Any = None
        self.restarts = 0

    def announce(self) -> None:
        if self.token is None:
            self.token = self.bus.declare_token("agent", self.turbine)

    def withdraw(self) -> None:
        if self.token is not None:
            self.token.undeclare()
            self.token = None

    @property
    def live(self) -> bool:
        return self.token is not None

    def handle(self, msg: AdmmBroadcast, outbox: list[tuple[str, object]],
               b: Broadcast | None = None) -> None:
        """Feed an ADMM broadcast to the agent; its answers go to ``outbox`` (frozen or dead:
        none). ``b``: the broadcast's ADMM form, made once for all the host's agents.
        (Measurements: the host filters them as they come and opens the steps together,
        :meth:`AgentHost.open_pending`.)"""
        if not self.live or self.frozen:
            return
        try:
            out = self.agent.on_broadcast(msg, b)
        except ValueError as exc:  # a message that does not fit this agent's state
            self.dropped(msg, exc)
            return
        outbox.extend(out)

    def dropped(self, msg: object, exc: ValueError) -> None:
        """``msg`` did not fit this agent's state: counted and logged, nothing answered."""
        self.errors += 1
        print(f"agent {self.turbine}: dropped {type(msg).__name__}: {exc}", flush=True)

    def report(self, name: str, timing: dict | None = None,
               control: dict | None = None) -> None:
        a = self.agent
        lone = timing is not None
        extra = {"broadcast_timing": timing, **(control or {})} if lone else {"hosted": True}
        # a hosted agent's traffic is counted once, in its host's report (one shared session)
        write_role_report(self.ctx, name, self.bus.counters() if lone else BusCounters(),
                          turbine=self.turbine,
                          steps=a.steps_done, admm_local_solves=a.iterations,
                          estimates_rejected=a.estimates_rejected, state_errors=self.errors,
                          filter_restarts=a.filter_restarts,
                          wall_clock_end=time.time(), **extra)


class AgentHost:
    """The agents of one process and the commands that fault them one by one."""

    def __init__(self, ctx: RoleContext, bus: Endpoint, turbines: list[int],
                 host: int | None) -> None:
        self.ctx, self.bus, self.host = ctx, bus, host
        self.agents = {i: HostedAgent(ctx, bus, i) for i in turbines}
        # every control message passes this (right key for its command, plausible step)
        self.control = ControlGuard(ctx.keys, ctx.scenario.controlled_steps,
                                    ctx.scenario.plant.time.h)
        self.outbox: list[tuple[str, object]] = []
        # the batch that iterates this host's agents of the running step, and the iterates of
        # it waiting to be published: (block, rows of the agents that answer, time_s)
        self.batch: AgentBatch | None = None
        self.blocks: list[tuple[IterateBlock, list[int], float]] = []
        self.reports: list[tuple[str, HostedAgent]] = []
        # per ADMM broadcast: seconds from arrival to the host taking it up (its wait for the
        # interpreter and a core) and from then to the last answer published (its agents' work)
        self.broadcasts = 0
        self.wait_s = self.busy_s = 0.0
        # per step: its first measurement's arrival → the last start-of-step state published
        # (the agents' filters and step set-ups; the step's ADMM cannot start before)
        self.step_start: dict[int, list[float]] = {}
        self._measured: set[int] = set()  # steps whose measurements wait in the outbox
        # measurements of the drained events, filtered but not yet opened: the host opens
        # its agents' steps together (one numpy pass sets their local QPs up)
        self._pending: list[tuple[HostedAgent, Measurement]] = []

    def on_received(self, ev: Received) -> float | None:
        """Handle one message (answers wait in the outbox); for an ADMM iteration's broadcast
        return when its handling began (for the timing), else None."""
        msg = ev.message
        t0 = time.monotonic()
        if isinstance(msg, Measurement) and msg.turbine in self.agents:
            self.step_start.setdefault(msg.step, [ev.t_recv_s, ev.t_recv_s])
            self._measured.add(msg.step)
        self.on_message(msg)
        if isinstance(msg, AdmmBroadcast) and not msg.done and msg.select_iteration == -1:
            self.broadcasts += 1
            self.wait_s += t0 - ev.t_recv_s
            return t0
        return None

    def flush(self) -> None:
        """Publish the outbox: a host's ADMM iterates of one (step, iteration) go out as one
        HostIterates on the host's key, its setpoints and its step data of a step as one
        HostSetpoints and one HostStepData; everything else (and a lone agent's) on its own
        key."""
        self.open_pending()
        out, self.outbox = self.outbox, []
        blocks, self.blocks = self.blocks, []
        with self.bus.burst():  # one burst (see Endpoint.burst): 2K + 1 messages at a step start
            self._publish(out, blocks)

    def _publish(self, out: list[tuple[str, object]],
                 blocks: list[tuple[IterateBlock, list[int], float]]) -> None:
        for block, rows, time_s in blocks:
            assert self.host is not None  # only a host batches (run_host)
            self.bus.publish(self.ctx.keys.host_iterates(self.host),
                             block_to_host(self.host, block, rows, time_s))
        # one batch per (step, iteration, evaluated): a step re-opened mid-iteration gives
        # start-of-step iterates (header iteration 0) beside the answers to iteration 0
        batch: dict[tuple[int, int, float], list[AdmmIterate]] = {}
        # a host's setpoints and step data: one message of each per step (a RowBlock)
        row_blocks: dict[tuple[type, int, float], list[Any]] = {}
        for key, message in out:
            if self.host is not None and isinstance(message, AdmmIterate):
                group = (message.step, message.iteration, float(message.extras[0]))
                batch.setdefault(group, []).append(message)
            elif self.host is not None and isinstance(message, Setpoint | StepData):  # HOST_BLOCKS
                row_blocks.setdefault((type(message), message.step, message.time_s),
                                      []).append(message)
            else:
                self.bus.publish(key, message)  # type: ignore[arg-type]
        for (kind, _, _), items in row_blocks.items():  # a step's data before its first iterates
            assert self.host is not None
            row_block, key_of = HOST_BLOCKS[kind]
            self.bus.publish(key_of(self.ctx.keys, self.host), row_block.of(self.host, items))
        for items in batch.values():
            self.bus.publish(self.ctx.keys.host_iterates(self.host),  # type: ignore[arg-type]
                             pack_iterates(self.host, items))  # type: ignore[arg-type]

    def measurements_answered(self, now: float) -> None:
        """The answers to the measurements just handled are published (at ``now``)."""
        for step in self._measured:
            self.step_start[step][1] = now
        self._measured.clear()

    def timing(self) -> dict:
        n = max(self.broadcasts, 1)
        starts = [end - first for first, end in self.step_start.values()]
        return {"broadcasts": self.broadcasts, "wait_ms": 1e3 * self.wait_s / n,
                "busy_ms": 1e3 * self.busy_s / n,
                "step_start_ms": 1e3 * float(np.median(starts)) if starts else None}

    def on_message(self, msg: object) -> None:
        if isinstance(msg, Measurement):
            hosted = self.agents.get(msg.turbine)
            if hosted is None or not hosted.live or hosted.frozen:
                return
            if any(h is hosted for h, _ in self._pending):
                self.open_pending()  # its earlier step first, as if one by one
            try:
                hosted.agent.observe(msg)
            except ValueError as exc:
                hosted.dropped(msg, exc)
                return
            self._pending.append((hosted, msg))
            return
        self.open_pending()  # in arrival order: the steps open before anything after them
        if isinstance(msg, AdmmBroadcast):
            b = broadcast_from_bus(msg)  # one decode for all (the agents only read its arrays)
            if b.done:
                self._finish(msg, b)
                return
            batched = self._iterate_batch(b) if self.host is not None else set()
            for i, hosted in self.agents.items():
                if i not in batched:
                    hosted.handle(msg, self.outbox, b)

    def _finish(self, msg: AdmmBroadcast, b: Broadcast) -> None:
        """The step's final broadcast: every agent in the step takes its own command (an agent
        without the selected iterate drops the broadcast alone), their power setpoints in one
        pass, each agent's setpoint to the outbox."""
        done: list[tuple[HostedAgent, float]] = []
        for hosted in self.agents.values():
            a = hosted.agent
            if not hosted.live or hosted.frozen or a.step != msg.step:
                continue
            try:
                done.append((hosted, a.finish_command(b)))
            except ValueError as exc:  # a broadcast that does not fit this agent's state
                hosted.dropped(msg, exc)
        if not done:
            return
        p_star_W = setpoints_W([h.agent for h, _ in done], [c0 for _, c0 in done])
        for (hosted, c0), p_W in zip(done, p_star_W.tolist(), strict=True):
            self.outbox.extend(hosted.agent.closed(msg.step, c0, p_W))

    def open_pending(self) -> None:
        """Open the steps of the filtered measurements: every agent's local QP set up in one
        pass (``AdmmAgent.begin_steps``), each agent's announcement to the outbox. An agent
        whose inputs are out of range drops its measurement alone (the others open one by
        one then)."""
        ready, self._pending = self._pending, []
        if not ready:
            return
        agents = [h.agent for h, _ in ready]
        try:
            firsts = AdmmAgent.begin_steps([a.admm for a in agents], [m.step for _, m in ready],
                                           [a.U_mps for a in agents],
                                           [a.ct_filtered for a in agents],
                                           [a.ct_prev for a in agents])
        except ValueError:
            for hosted, m in ready:
                a = hosted.agent
                try:
                    first = a.admm.begin_step(m.step, a.U_mps, a.ct_filtered, a.ct_prev)
                except ValueError as exc:
                    hosted.dropped(m, exc)
                    continue
                self.outbox.extend(a.opened(m, first))
            return
        for (hosted, m), first in zip(ready, firsts, strict=True):
            self.outbox.extend(hosted.agent.opened(m, first))

    def _iterate_batch(self, b: Broadcast) -> set[int]:
        """Answer an ADMM iteration's broadcast for the agents of the host's batch; returns
        the turbines it answered for (the others — a done or re-opening broadcast, an agent
        outside the batch — take the one-by-one path)."""
        if b.done or b.select_iteration != -1:
            return set()
        taking = {i: h for i, h in self.agents.items()
                  if h.live and not h.frozen and h.agent.step == b.step}
        batch = self.batch
        members = {} if batch is None or batch.step != b.step \
            or batch.next_iteration != b.iteration else {
                i: h for i, h in taking.items() if h.agent.admm.batch is batch}
        if not members:  # a new step (or a re-opened one): batch the agents that set it up
            members = {i: h for i, h in taking.items() if h.agent.admm.fresh}
            if not members:
                return set()
            batch = self.batch = AdmmAgent.batched([h.agent.admm for h in members.values()])
        assert batch is not None
        try:
            block = batch.iterate(b)
        except ValueError as exc:  # a broadcast that does not fit the agents' state
            for h in members.values():
                h.errors += 1
            print(f"host {self.host}: agents {sorted(members)} dropped a broadcast: {exc}",
                  flush=True)
            return set(members)
        for h in members.values():
            h.agent.iterations += 1
        first = next(iter(members.values()))
        self.blocks.append((block, [h.agent.admm.row for h in members.values()],
                            first.agent.time_s))
        return set(members)

    def on_command(self, cmd: HostCommand) -> None:
        self.open_pending()  # what arrived before the command is answered as before it
        hosted = self.agents[cmd.turbine]
        if cmd.action == "kill":
            hosted.withdraw()
        elif cmd.action == "freeze":
            hosted.frozen = True
        elif cmd.action == "thaw":
            hosted.frozen = False
        elif cmd.action == "restart":
            hosted.withdraw()
            # the predecessor's numbers stay on record, as a restarted process keeps its report
            self.reports.append((_agent_name(cmd.turbine, hosted.restarts), hosted))
            fresh = HostedAgent(self.ctx, self.bus, cmd.turbine)
            fresh.restarts = hosted.restarts + 1
            self.agents[cmd.turbine] = fresh
            fresh.announce()

    def write_reports(self, timing: dict | None) -> None:
        """Every agent's report (a lone agent's carries its process's broadcast timing)."""
        for name, hosted in self.reports:
            hosted.report(name)
        for i, hosted in self.agents.items():
            hosted.report(_agent_name(i, hosted.restarts), timing,
                          self.control.report() if timing is not None else None)


def _agent_name(turbine: int, restarts: int) -> str:
    return agent_role_name(turbine, restarts)


def _read_commands(bus: Endpoint, turbines: set[int]) -> None:
    """stdin → host commands on the bus queue (a thread); EOF → StdinClosed."""
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            bus.post(parse_command(line, turbines))
        except ValueError as err:
            print(f"host: {err}", flush=True)
    bus.post(StdinClosed())


def run_host(ctx: RoleContext, turbines: list[int], host: int | None,
             commands_stdin: bool = False) -> int:
    """Run the agents ``turbines`` in this process until STOP, SIGTERM or the launcher leaves.

    ``host``: the host's id (its log/result keys, ``roles/host-<id>.json``); None for a
    single agent started alone (``wfdmpc agent --turbine i``).
    """
    stop = StopFlag()
    keys = ctx.keys
    # a lone agent keeps the session name it always had; a host is named by its id
    role, ident = ("host", host) if host is not None else ("agent", turbines[0])
    with ctx.endpoint(role, ident) as bus:
        state = AgentHost(ctx, bus, turbines, host)
        for sel, kind in keys.subscriptions(role, turbines, host):  # own turbines' and host's
            bus.subscribe(sel, kind)
        for hosted in state.agents.values():  # tokens after the subscriptions (no race)
            hosted.announce()
        who = (f"agent WT{turbines[0] + 1}" if host is None else
               f"host {host} (WT{turbines[0] + 1}..WT{turbines[-1] + 1})")
        print(f"{who}: on the bus as farm '{keys.farm}'; waiting for measurements and the "
              "aggregator's broadcasts", flush=True)
        if commands_stdin:
            threading.Thread(target=_read_commands, args=(bus, set(turbines)), daemon=True,
                             name="host-commands").start()
        while not stop:
            event = bus.recv(timeout_s=POLL_S)
            if event is None:
                continue
            # everything queued now, then one flush: a burst (the plant's measurements) or an
            # iteration's broadcast is answered by one message per host
            began: list[float] = []
            for ev in (event, *bus.drain()):
                if is_launcher_gone(ev, ctx) or isinstance(ev, StdinClosed):
                    stop.set()
                elif isinstance(ev, HostCommand):
                    state.on_command(ev)
                elif isinstance(ev, Received):
                    msg = ev.message
                    if isinstance(msg, Control):
                        if state.control.admit(ev.key, msg) and msg.command is Command.STOP:
                            stop.set()  # the run is over (plant/end) or aborted (control)
                        continue
                    if isinstance(msg, Measurement) and msg.turbine in state.agents:
                        state.control.seen(msg.step)
                    if (t0 := state.on_received(ev)) is not None:
                        began.append(t0)
            state.flush()
            state.measurements_answered(time.monotonic())
            if began:
                state.busy_s += time.monotonic() - began[0]
        state.write_reports(None if host is not None else state.timing())
        if host is not None:
            write_role_report(ctx, f"host-{host}", bus.counters(), host=host,
                              turbines=turbines, agents=len(turbines),
                              broadcast_timing=state.timing(), **state.control.report(),
                              peak_rss_MB_per_agent=peak_rss_MB() / len(turbines),
                              pss_MB_per_agent=_per_agent(pss_MB(), len(turbines)))
    return 0


def _per_agent(value: float | None, n: int) -> float | None:
    return None if value is None else value / n


def _run(args: argparse.Namespace) -> int:
    ctx = role_context(args)
    if (args.turbine is None) == (args.turbines is None):
        raise SystemExit("agent: give exactly one of --turbine I or --turbines SPEC")
    try:
        turbines = ([turbine_index(args.turbine, ctx.n_turbines)] if args.turbines is None
                    else parse_turbines(args.turbines, ctx.n_turbines))
    except UsageError:
        raise
    except ValueError as err:
        raise UsageError(str(err)) from None
    if args.host is not None and args.host < 0:
        raise UsageError(f"--host {args.host} is out of range (allowed: ≥ 0)")
    return run_host(ctx, turbines, args.host, args.commands_stdin)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("agent", help="run one turbine agent, or a host of several (Kalman "
                       "filter + ADMM each) on the bus")
    p.add_argument("--turbine", type=int,
                   help="turbine number, counted from 1 as in the paper (WT1 = 1)")
    p.add_argument("--turbines", metavar="SPEC",
                   help="several agents in this process, e.g. 1-32 or 1-4,9 (WT1 = 1)")
    p.add_argument("--host", type=int, help="this host's id (0-based) for its report")
    p.add_argument("--commands-stdin", action="store_true",
                   help="read fault commands (kill|freeze|thaw|restart TURBINE) on stdin; "
                        "leave at end of input (used by the launcher)")
    add_role_arguments(p)
    p.set_defaults(func=_run)
