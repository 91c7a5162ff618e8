"""The launcher: a whole distributed deployment from one scenario, and nothing left behind.

Starts a Zenoh router and the roles — plant, reference, aggregator and the turbine agents
(one process each, or packed into agent hosts) — each a fresh interpreter (``python -m wfdmpc
ROLE``; up to :data:`PEER_MESH_MAX_ROLES` of them meshed as Zenoh peers, more as the router's
clients), waits for every liveliness token, starts
the run, injects the planned faults, and on the plant's STOP (or a crash, or Ctrl-C) stops every
process and merges the roles' results into ``summary.json``. Logs go to ``DIR/logs/``.
"""

from __future__ import annotations

import json
import math
import shutil
import signal
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from wfdmpc.bus.codec import Limits
from wfdmpc.bus.endpoint import Endpoint
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import FAULT_CODES, FaultEvent
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port
from wfdmpc.closedloop.warmup_cache import caches_ready
from wfdmpc.config import Scenario, scenario_to_toml
from wfdmpc.io.progress import StepsBar
from wfdmpc.io.provenance import provenance
from wfdmpc.io.run_summary import RunSummary, read_summary, utc_now
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch.driver import follow, wait_tokens
from wfdmpc.launch.faults import Fault
from wfdmpc.launch.plan import (
    RoleSpec,
    agent_role,
    common_role_args,
    deployment_roles,
    needed_tokens,
    with_resolved_packing,
)
from wfdmpc.launch.role import DEFAULT_FARM, LAUNCHER_ID
from wfdmpc.launch.supervisor import ProcessGroup

ROUTER_WAIT_S = 60.0  # a secure router on a loaded 2-core machine took over 20 s to listen
ACL_DENIAL_LOG = "acl-denials.jsonl"  # under DIR/logs/: what the secure router refused
# A plain local deployment of at most this many roles meshes them as Zenoh peers (n(n−1)/2
# direct links: 120 at 16), sparing every message the router hop: bench admm --agents 64 (2
# hosts, 5 roles) took 0.086–0.106 s per step against 0.104–0.109 through the router (3 runs
# each, alternating; the bus part of an iteration 0.61–0.86 against 0.95–1.08 ms). On a quiet
# machine the gain vanishes: the bus part shrinks (0.46–0.83 against 0.68–0.84 ms) but the
# hosts' part grows by as much (their sessions now route), 0.062–0.084 s against 0.064–0.078
# s per step (3 runs each, alternating, with the verifier at +19 against +5 too). Larger
# ones (one process per agent) stay clients of the router: 64 lone agents would mesh into
# 2000+ links. A secure deployment always goes through its ACL router (its own bus plan).
PEER_MESH_MAX_ROLES = 16
SHUTDOWN_WAIT_S = 30.0
MONITOR_SUBSCRIBED_WAIT_S = 10.0  # bound on seeing the monitor's subscriptions (ms, normally)


@dataclass(frozen=True)
class MonitorPlan:
    """Start the web monitor with the deployment: HTTP ``port`` on ``bind`` (loopback unless
    the user said otherwise)."""

    port: int
    bind: str = "127.0.0.1"

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.bind in ("0.0.0.0", "::") else self.bind
        return f"http://{host}:{self.port}/"


class DeploymentError(RuntimeError):
    """The deployment could not start or a role crashed."""


@dataclass(frozen=True)
class DeploymentBus:
    """How a deployment's processes reach each other: the router and each role's bus options.

    ``router_args``: the router role's command line after ``wfdmpc``; ``port``: the router's
    TCP/TLS port, waited for before the roles start; ``connect``: the endpoint the roles connect
    to; ``role_args(name)``: extra options of role ``name`` (e.g. ``--bus-config FILE`` for its
    TLS certificate); ``launcher``: the launcher's own session settings.
    """

    router_args: tuple[str, ...]
    port: int
    connect: str
    launcher: BusSettings
    role_args: Callable[[str], list[str]] = field(default=lambda name: [])
    acl: bool = False  # the router enforces an ACL: it logs denials to DIR/logs/

    @classmethod
    def loopback(cls, mesh: bool = False) -> DeploymentBus:
        """A plain-TCP router on a free loopback port (the default). With ``mesh`` the roles
        are Zenoh peers: they find each other through the router (gossip) and then talk over
        direct loopback links, the router only brokering until a link is up; else they are
        its clients and every message passes it."""
        port = free_loopback_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        peer = ["--bus-mode", "peer"] if mesh else []
        return cls(router_args=("router", "--listen", endpoint), port=port, connect=endpoint,
                   launcher=BusSettings(mode="client", connect=(endpoint,)),
                   role_args=lambda name: list(peer))


def bus_mesh(n_roles: int) -> bool:
    """Whether a plain local deployment of ``n_roles`` roles meshes them as Zenoh peers."""
    return n_roles <= PEER_MESH_MAX_ROLES


def _wait_port(port: int, timeout_s: float, group: ProcessGroup) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if group.crashed():
            raise DeploymentError(f"router exited early; see {group.log_dir}/router.log")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise DeploymentError(f"router did not listen on port {port} within {timeout_s} s")


def run_distributed(scenario: Scenario, out_dir: Path, *, progress: bool = True,
                    faults: list[Fault] | None = None, farm: str = DEFAULT_FARM,
                    on_start: Callable[[Endpoint], None] | None = None,
                    bus_plan: DeploymentBus | None = None,
                    monitor: MonitorPlan | None = None) -> dict:
    """Run ``scenario`` with its roles as processes (agents packed into hosts as
    ``[distributed] agents_per_process`` says); return the merged summary.

    ``on_start(bus)`` is called with the launcher's own bus endpoint right after the run
    starts (tests use it to put hostile messages on the roles' keys). ``bus_plan`` says how the
    processes connect (default: a plain router on loopback). ``monitor``: also start the web
    monitor role (its URL is printed once it serves). With ``progress``, start-up says what it
    waits for.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = with_resolved_packing(scenario)  # the roles read the packing in use
    for stale in ("verification.jsonl", "logs/faults.jsonl", "logs/rejoins.json"):
        (out_dir / stale).unlink(missing_ok=True)
    if (out_dir / "roles").is_dir():  # a previous run's reports would be merged as this one's
        shutil.rmtree(out_dir / "roles")
    scenario_path = out_dir / "scenario.toml"
    scenario_path.write_text(scenario_to_toml(scenario))
    # fill the spin-up and warm-up caches once, before the roles read them
    if not caches_ready(scenario):
        # imported here: the plant's solver (and the warm-up's MPC, to build it) only when the
        # caches are missing; a launcher that finds them imports neither (0.8 s of its start)
        from wfdmpc.closedloop.warmup import starting_state

        starting_state(
            scenario, on_progress=StepsBar(f"{scenario.name} spin-up", progress),
            on_warmup=StepsBar(f"{scenario.name} warm-up", progress))
    n = scenario.plant.turbines.count
    roles = deployment_roles(scenario)
    plan = bus_plan or DeploymentBus.loopback(mesh=bus_mesh(len(roles) + (monitor is not None)))
    common = common_role_args(str(scenario_path), plan.connect, farm, str(out_dir))

    def start(spec: RoleSpec) -> None:
        group.start(spec.name, [*spec.argv, *common, *plan.role_args(spec.name)],
                    stdin_pipe=spec.commands_stdin)

    faults = sorted(faults or [])
    wall0 = time.perf_counter()
    started_utc = utc_now()
    status = "failed"
    startup_s = None
    marks = PhaseClock()
    with ProcessGroup(out_dir / "logs") as group:
        deny_log = ["--deny-log", str(out_dir / "logs" / ACL_DENIAL_LOG)] if plan.acl else []
        group.start("router", [*plan.router_args, *deny_log])
        # a secure router on a loaded machine can take long to listen (ROUTER_WAIT_S)
        _wait_port(plan.port, max(ROUTER_WAIT_S, scenario.distributed.startup_timeout_s), group)
        bus = _launcher_endpoint(scenario, plan.launcher, farm)
        marks.mark("router")  # the router listening and the launcher on the bus
        try:
            t_roles = time.perf_counter()
            for spec in roles:
                start(spec)
            if monitor is not None:
                group.start("monitor", ["monitor", "--port", str(monitor.port), "--bind",
                                        monitor.bind, *common, *plan.role_args("monitor")])
            _wait_tokens(bus, group, n, scenario.distributed.startup_timeout_s, progress)
            if monitor is not None:  # it holds no token (it publishes nothing): its port says
                _wait_port(monitor.port, scenario.distributed.startup_timeout_s, group)
                # and its subscriptions have reached the router: it declares the fault events
                # (which only it follows here) last, and the router takes one session's
                # declarations in order; else the first steps' measurements could pass it by
                # (the plant is ready the moment its token is up)
                bus.wait_subscribers(bus.keys.fault_event(), MONITOR_SUBSCRIBED_WAIT_S)
                print(f"monitor: {monitor.url}", flush=True)
            startup_s = time.perf_counter() - t_roles
            marks.mark("roles")
            faulter = Faulter(group, bus, roles, start, scenario)
            status = _drive(bus, group, scenario, faults, faulter, progress, on_start, marks)
        finally:
            bus.close()  # roles that follow the launcher see its token go and exit
            group.wait([r for r in group.roles if r != "router"], SHUTDOWN_WAIT_S)
    marks.mark("shutdown")  # the roles' exits and the router's stop (the group's exit)
    summary = merge_results(out_dir, n, time.perf_counter() - wall0, status,
                            started_utc=started_utc)
    marks.mark("merge")
    summary["startup_s"] = startup_s
    summary["launch_phases_s"] = marks.phases()
    summary["agents_per_process"] = max(len(r.turbines) for r in roles)
    summary["agent_processes"] = sum(1 for r in roles if r.turbines)  # as started
    write_json_atomic(out_dir / "summary.json", summary)
    return summary


class PhaseClock:
    """Where a deployment's wall time goes: ``mark(name)`` ends phase ``name`` (started where
    the previous one ended); ``phases()`` → {name: seconds} in order."""

    def __init__(self) -> None:
        self._last = time.perf_counter()
        self._phases: dict[str, float] = {}

    def mark(self, name: str) -> None:
        now = time.perf_counter()
        self._phases[name] = self._phases.get(name, 0.0) + now - self._last
        self._last = now

    def phases(self) -> dict[str, float]:
        return dict(self._phases)


def _launcher_endpoint(scenario: Scenario, settings: BusSettings, farm: str):
    keys = FarmKeys(farm)
    bus = Endpoint(settings, keys, "launcher",
                   LAUNCHER_ID, Limits(scenario.plant.turbines.count, scenario.control.horizon))
    for sel, kind in keys.subscriptions("launcher"):
        bus.subscribe(sel, kind)
    return bus


def _wait_tokens(bus, group: ProcessGroup, n: int, timeout_s: float,
                 progress: bool = False) -> None:
    need = needed_tokens(n)
    shown: list[str] = []

    def check() -> None:
        if progress and (line := startup_line(need, bus.alive_peers())) not in shown:
            print(f"start-up: {line}", flush=True)
            shown.append(line)
        if crashed := group.crashed():
            names = ", ".join(r.name for r in crashed)
            raise DeploymentError(f"role(s) {names} exited during start-up; see "
                                  f"{group.log_dir}/<role>.log")

    if missing := wait_tokens(bus, n, timeout_s, check):
        raise DeploymentError(f"no liveliness token from {', '.join(missing[:10])} "
                              f"within {timeout_s} s")
    if progress:
        print(f"start-up: {startup_line(need, bus.alive_peers())}: starting the run", flush=True)


def startup_line(need: set[tuple[str, str]], up: set[tuple[str, str]]) -> str:
    """``agents up 37/64, plant up, reference waiting, …``: who has announced itself."""
    agents = {x for x in need if x[0] == "agent"}
    parts = [f"agents up {len(agents & up)}/{len(agents)}"]
    for token in sorted(need - agents):
        parts.append(f"{token[0] if token[1] == '0' else token[1]} "
                     f"{'up' if token in up else 'waiting'}")
    return ", ".join(parts)


class Faulter:
    """Injects the planned faults into the processes of a running deployment.

    A lone agent process is faulted with signals (SIGKILL, SIGSTOP/SIGCONT), an agent inside a
    host through the host's command pipe (``kill|freeze|thaw|restart T``), a whole host with
    signals. In simulation (not ``real_time``) a restart holds the plant's clock — the
    launcher's ``alive/launcher/hold-<T>`` token — until the new agent has announced itself
    (bounded by ``startup_timeout_s``), so it rejoins however fast the run steps.
    """

    def __init__(self, group: ProcessGroup, bus, roles: list[RoleSpec],
                 start: Callable[[RoleSpec], None], scenario: Scenario) -> None:
        self.group, self.bus, self.start = group, bus, start
        self.hold_enabled = not scenario.distributed.real_time
        self.h_s = scenario.plant.time.h
        self.hold_timeout_s = scenario.distributed.startup_timeout_s
        self.home: dict[int, RoleSpec] = {t: r for r in roles for t in r.turbines}
        self.hosts: list[RoleSpec] = [r for r in roles if r.turbines]
        self.restarts: dict[int, int] = {}
        self.thaw: list[tuple[int, Callable[[], object]]] = []  # (step, action)
        self.thaw_events: list[tuple[int, list[int]]] = []  # (step, turbines thawed then)
        # turbine -> (hold token or None, monotonic s, wall time, step) of a pending restart
        self.holds: dict[int, tuple[Any, float, float, int]] = {}
        self.rejoins: list[dict] = []  # restart → announced: steps and wall seconds

    def turbines_of(self, f: Fault) -> list[int]:
        """The turbines a fault hits (a host's: all it holds)."""
        return list(self.hosts[f.host].turbines) if f.host is not None else [f.turbine]

    def _lone(self, turbine: int) -> bool:
        return len(self.home[turbine].turbines) == 1 and not self.home[turbine].commands_stdin

    def inject(self, f: Fault, step: int, h: float) -> None:
        g = self.group
        thaw_step = round((f.at_s + f.duration_s) / h)
        if f.kind in ("freeze", "freeze-host"):  # the monitor hears the thaw on the bus too
            self.thaw_events.append((thaw_step, self.turbines_of(f)))
        if f.host is not None:
            name = self.hosts[f.host].name
            if f.kind == "kill-host":
                g.signal(name, signal.SIGKILL)
            else:
                g.signal(name, signal.SIGSTOP)
                self.thaw.append((thaw_step, lambda: g.signal(name, signal.SIGCONT)))
            return
        t, role = f.turbine, self.home[f.turbine]
        if f.kind == "kill":
            if self._lone(t):
                g.signal(role.name, signal.SIGKILL)
            else:
                g.send(role.name, f"kill {t}")
        elif f.kind == "freeze":
            if self._lone(t):
                g.signal(role.name, signal.SIGSTOP)
                self.thaw.append((thaw_step, lambda: g.signal(role.name, signal.SIGCONT)))
            else:
                g.send(role.name, f"freeze {t}")
                self.thaw.append((thaw_step, lambda: g.send(role.name, f"thaw {t}")))
        elif f.kind == "restart":
            self._hold(t, step)
            if not self._lone(t) and g.roles[role.name].alive():
                g.send(role.name, f"restart {t}")
                return
            if g.roles[role.name].alive():
                g.signal(role.name, signal.SIGKILL)
                g.roles[role.name].popen.wait(timeout=10)
            self.restarts[t] = self.restarts.get(t, 0) + 1
            fresh = agent_role(t, self.restarts[t])
            self.home[t] = fresh
            self.start(fresh)

    def _hold(self, turbine: int, step: int) -> None:
        token = self.bus.declare_token("launcher", f"hold-{turbine}") \
            if self.hold_enabled else None
        self.holds[turbine] = (token, time.monotonic(), time.time(), step)

    def on_step(self, step: int) -> None:
        for at, action in [x for x in self.thaw if x[0] <= step]:
            action()
            self.thaw.remove((at, action))
        for event in [x for x in self.thaw_events if x[0] <= step]:
            self.thaw_events.remove(event)
            _publish_fault_events(self.bus, "thaw", event[1], step, step * self.h_s)

    def on_liveness(self, ev, step: int) -> None:
        """A restarted agent's token: release the plant's clock, note the rejoin latency."""
        if ev.role != "agent" or not ev.alive or not ev.ident.isdigit():
            return
        t = int(ev.ident)
        if t in self.holds:
            token, t0, wall0, step0 = self.holds.pop(t)
            if token is not None:
                token.undeclare()
            self.rejoins.append({"turbine": t, "restart_step": step0,
                                 "announced_step": step, "announced_s": time.monotonic() - t0,
                                 "restart_wall_time": wall0})

    def expire(self) -> None:
        """A restart that never announced releases the clock after ``startup_timeout_s``."""
        now = time.monotonic()
        for t, (token, t0, _, _) in list(self.holds.items()):
            if now - t0 > self.hold_timeout_s:
                if token is not None:
                    token.undeclare()
                del self.holds[t]


def _drive(bus, group: ProcessGroup, scenario: Scenario, faults: list[Fault],
           faulter: Faulter, progress: bool, on_start, marks: PhaseClock | None = None) -> str:
    """Start the run, follow the plant's steps, inject faults; returns the run status."""
    h = scenario.plant.time.h
    steps = scenario.controlled_steps
    bar = tqdm(total=steps, desc=f"{scenario.name} distributed", unit="step",
               disable=not progress, dynamic_ncols=True)
    pending = list(faults)

    def check(done: int) -> str | None:
        if crashed := [r for r in group.crashed() if r.name in ("plant", "aggregator",
                                                                "reference", "router")]:
            raise DeploymentError(f"role {crashed[0].name} crashed; see {crashed[0].log_path}")
        if group.roles["plant"].popen.poll() is not None:
            return "complete" if done >= steps else "interrupted"
        faulter.expire()
        return None

    def on_step(step: int) -> None:
        if marks is not None and step == 0:
            marks.mark("first_step")  # START → the plant's first step announcement
        bar.update(step + 1 - bar.n)
        faulter.on_step(step)
        while pending and pending[0].at_s <= step * h:
            f = pending.pop(0)
            # the fault's time is taken before it is injected: a hosted agent's kill is seen by
            # the aggregator within a millisecond, often before the log line could be written
            injected_at = time.time()
            faulter.inject(f, step, h)
            _log_fault(group.log_dir, f, step, faulter.turbines_of(f), injected_at)
            _announce_fault(bus, f, step, step * h, faulter.turbines_of(f))
            if progress:
                who = f"host {f.host}" if f.host is not None else f"WT{f.number}"
                bar.write(f"fault: step {step}: {f.kind} {who}'s agent"
                          f"{'s' if f.host is not None else ''}")

    try:
        status, _ = follow(bus, steps, h_s=h, on_start=on_start, on_step=on_step,
                           on_liveness=faulter.on_liveness, check=check)
        if marks is not None:
            marks.mark("stepping")
        group.wait(["plant"], SHUTDOWN_WAIT_S)
        return status
    finally:
        bar.close()
        _write_rejoins(group.log_dir, faulter.rejoins)


def _announce_fault(bus, f: Fault, step: int, t_s: float, turbines: list[int]) -> None:
    """Publish an injected fault on ``fault`` (a monitor subscribes to it), one event per
    turbine it hits (a host's fault: every agent of the host)."""
    _publish_fault_events(bus, f.kind.removesuffix("-host"), turbines, step, t_s, f.duration_s)


def _publish_fault_events(bus, kind: str, turbines: list[int], step: int, t_s: float,
                          duration_s: float = 0.0) -> None:
    """One FAULT_EVENT of ``kind`` (a FAULT_CODES name) per turbine index, on ``fault``."""
    code = FAULT_CODES.index(kind)
    for turbine in turbines:
        bus.publish(bus.keys.fault_event(), FaultEvent(
            step=step, time_s=t_s, turbine=turbine, fault=code, duration_s=duration_s))


def _write_rejoins(log_dir: Path, rejoins: list[dict]) -> None:
    if rejoins:
        write_json_atomic(Path(log_dir) / "rejoins.json", {"rejoins": rejoins})


def _log_fault(log_dir: Path, f: Fault, step: int, turbines: list[int],
               wall_time: float) -> None:
    with open(Path(log_dir) / "faults.jsonl", "a") as fh:
        fh.write(json.dumps({"kind": f.kind, "turbine": None if f.host is not None else f.number,
                             "host": f.host,
                             "turbines": turbines, "at_s": f.at_s, "duration_s": f.duration_s,
                             "step": step, "wall_time": wall_time}) + "\n")


def _drop_detection_s_max(out_dir: Path, dropped: list[dict]) -> float | None:
    """Wall seconds from each injected kill/freeze to the aggregator's exclusion of that agent."""
    path = Path(out_dir) / "logs" / "faults.jsonl"
    if not path.exists():
        return None
    delays = []
    for line in path.read_text().splitlines():
        f = json.loads(line)
        if f["kind"] not in ("kill", "freeze", "kill-host", "freeze-host"):
            continue
        for turbine in f.get("turbines", [f["turbine"]]):
            after = [d["wall_time"] - f["wall_time"] for d in dropped
                     if d["turbine"] == turbine and d["wall_time"] >= f["wall_time"] - 1e-3]
            delays.append(min(after) if after else float("inf"))
    return max(delays) if delays else None


def _acl_denials(out_dir: Path) -> int | None:
    """Denials the secure router logged (``logs/acl-denials.jsonl``); None: no ACL log."""
    path = Path(out_dir) / "logs" / ACL_DENIAL_LOG
    if not path.exists():
        return None
    return sum(int(json.loads(line).get("count", 1)) for line in path.read_text().splitlines()
               if line.strip())


def _rejoin_latency(out_dir: Path, rejoined: list[dict]) -> dict:
    """From each planned restart to the first step the aggregator counted the agent in again:
    ``rejoin_latency_steps_max`` (control steps) and ``rejoin_latency_s_max`` (wall s); None
    without restarts, inf for a restart that never rejoined."""
    path = Path(out_dir) / "logs" / "faults.jsonl"
    restarts = [f for f in (json.loads(x) for x in path.read_text().splitlines())
                if f["kind"] == "restart"] if path.exists() else []
    if not restarts:
        return {"rejoin_latency_steps_max": None, "rejoin_latency_s_max": None}
    steps, secs = [], []
    for f in restarts:
        index = f.get("turbines", [f["turbine"]])[0]  # "turbines": bus indices; "turbine": WT no.
        back = [r for r in rejoined if r["turbine"] == index and r["step"] >= f["step"]
                and r.get("wall_time", math.inf) >= f["wall_time"] - 1e-3]
        first = min(back, key=lambda r: r["step"]) if back else None
        steps.append(first["step"] - f["step"] if first else math.inf)
        secs.append(first["wall_time"] - f["wall_time"] if first and "wall_time" in first
                    else math.inf)
    return {"rejoin_latency_steps_max": max(steps), "rejoin_latency_s_max": max(secs)}


def iteration_breakdown_ms(aggregator: dict, processes: list[dict]) -> dict | None:
    """Mean ADMM iteration (ms) split into what adds up to it, from the aggregator's clock and
    every agent process's: ``aggregator`` (its z-update, stopping test, publish), ``agents``
    (the slowest process's local solves and publishes per broadcast), ``waiting`` (that
    process's broadcast waiting for its interpreter and a core), ``bus`` (the rest of the
    round trip: transport and decoding both ways); ``total`` is their sum."""
    clock = aggregator.get("iteration_timing")
    timings = [p["broadcast_timing"] for p in processes if p.get("broadcast_timing")]
    if not clock or not clock.get("iterations") or not timings:
        return None
    slowest = max(timings, key=lambda t: t["busy_ms"] + t["wait_ms"])
    agents, waiting = slowest["busy_ms"], slowest["wait_ms"]
    bus = max(clock["round_ms"] - agents - waiting, 0.0)
    return {"aggregator": clock["aggregator_ms"], "agents": agents, "bus": bus,
            "waiting": waiting, "total": clock["aggregator_ms"] + agents + bus + waiting,
            "iterations": clock["iterations"]}


def step_breakdown_ms(plant: dict, records: list[dict], processes: list[dict]
                      ) -> dict | None:
    """Medians (ms) of what a distributed control step is made of: ``control`` (the plant's
    measurements published → every owed setpoint in, which the three after it add up to with
    the bus between them), ``agents_step_start`` (the slowest agent process: its first
    measurement in → the last start-of-step state out: filters and local QP set-ups),
    ``aggregator_gather`` (the step's first message at the aggregator → its ADMM starts),
    ``admm`` (the iterations) and ``plant_flow`` (the flow solver's step, after the control)."""
    starts = [p["broadcast_timing"]["step_start_ms"] for p in processes
              if (p.get("broadcast_timing") or {}).get("step_start_ms") is not None]
    gathers = [r["gather_s"] for r in records if "gather_s" in r]
    admm = [r["admm_wall_s"] for r in records if "admm_wall_s" in r]
    if not records or plant.get("mpc_solve_s_median") is None:
        return None  # (``plant``: the plant's summary as a JSON dict)
    med = lambda v: 1e3 * float(np.median(v)) if v else None  # noqa: E731
    return {"control": 1e3 * plant["mpc_solve_s_median"],
            "agents_step_start": max(starts) if starts else None,
            "aggregator_gather": med(gathers), "admm": med(admm),
            "plant_flow": 1e3 * plant["plant_step_s_median"]
            if plant.get("plant_step_s_median") is not None else None}


def _deadline_cuts(records: list[dict]) -> dict:
    """Real-time mode: steps the wall-time cap ended before the tolerance, and their gap."""
    cut = [r for r in records if r.get("status") == "time_limit"]
    gaps = [r["max_ct_gap"] for r in cut if r.get("verified")]
    return {"steps_cut_by_deadline": len(cut),
            "cut_steps_max_ct_gap": float(np.nanmax(gaps)) if gaps else None}


def merge_results(out_dir: Path, n_turbines: int, wall_s: float, status: str, *,
                  started_utc: str | None = None) -> dict:
    """The plant's summary plus the distributed-only numbers from the other roles' files.

    ``status`` is the launcher's (complete, interrupted or failed); a plant that failed or was
    aborted keeps its status. The provenance becomes the launcher's (this process): it owns the run.
    """
    out_dir = Path(out_dir)
    summary_path = out_dir / "summary.json"
    plant = read_summary(summary_path) if summary_path.exists() else RunSummary()
    summary = plant.to_json_dict()
    roles = {}
    for p in sorted((out_dir / "roles").glob("*.json")) if (out_dir / "roles").exists() else []:
        roles[p.stem] = json.loads(p.read_text())
    agents = [r for name, r in roles.items() if name.startswith("agent-")]
    # memory per agent: a host's PSS/RSS divided by the agents it holds; a lone agent's own
    hosts = [r for name, r in roles.items() if name.startswith("host-")]
    lone = [r for r in agents if not r.get("hosted")]
    rss = [r["peak_rss_MB_per_agent"] for r in hosts] + [r["peak_rss_MB"] for r in lone]
    pss = [r["pss_MB_per_agent"] for r in hosts] + [r["pss_MB"] for r in lone]
    records = []
    vpath = out_dir / "verification.jsonl"
    if vpath.exists():
        for line in vpath.read_text().splitlines():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                break  # a line cut by a kill: everything before it is intact
    verified = [r for r in records if r.get("verified")]
    its = np.array([r["iterations"] for r in records], dtype=float)
    gaps = np.array([r["max_ct_gap"] for r in verified], dtype=float)
    rel = np.array([abs(r["rel_objective_gap"]) for r in verified], dtype=float)
    agg = roles.get("aggregator", {})
    planned = summary.get("steps_planned", summary.get("steps", 0))
    # agents that leave once the run is over are not faults
    dropped = [d for d in agg.get("dropped", []) if d.get("step", 0) < planned]
    now = utc_now()
    merged = plant.updated(**provenance(), **{
        "started_utc": started_utc or plant.started_utc, "ended_utc": now, "heartbeat_utc": now,
        "mode": "distributed",
        # the plant's word wins for a failed or an aborted run
        "status": plant.status if plant.status in ("failed", "aborted") else status,
        "wall_s": wall_s,
        "agent_processes": len({r["pid"] for r in agents} | {r["pid"] for r in hosts}),
        "admm_iterations_mean": float(its.mean()) if its.size else None,
        "admm_iterations_median": float(np.median(its)) if its.size else None,
        "admm_wall_s_median": float(np.median([r["admm_wall_s"] for r in records]))
        if records else None,
        "admm_iterations_max": int(its.max()) if its.size else None,
        "max_ct_gap_vs_centralized": float(np.nanmax(gaps)) if gaps.size else None,
        "max_rel_objective_gap": float(np.nanmax(rel)) if rel.size else None,
        "verified_steps": len(verified),
        "admm_steps": len(records),
        "admm_status_counts": {s: sum(r["status"] == s for r in records)
                               for s in sorted({r["status"] for r in records})},
        "messages_total": int(sum(r.get("messages_sent", 0) for r in roles.values())),
        "bad_messages_dropped": int(sum(r.get("bad_messages_dropped", 0)
                                        for r in roles.values())),
        # control messages a role refused (wrong key for the command, implausible step)
        "control_messages_dropped": int(sum(r.get("control_dropped", 0)
                                            for r in roles.values())),
        # iterates the aggregator refused (implausible power, excluded agent, bad extras)
        "aggregator_messages_dropped": int(agg.get("messages_dropped", 0)),
        "agents_excluded_for_lying": agg.get("excluded_liars", []),
        "verify_gap_steps": len(agg.get("verify_gap_steps", [])),
        "audited_steps": len(agg.get("audited_steps", [])),
        "agents_excluded_by_audit": [e["turbine"] for e in agg.get("excluded_by_audit", [])],
        "audit_replay_ms_max": max((a["replay_ms"] for a in agg.get("audited_steps", [])),
                                   default=None),
        "acl_denials": _acl_denials(out_dir),
        "rss_MB_per_agent": float(np.median(rss)) if rss else None,
        "pss_MB_per_agent": float(np.median(pss))
        if pss and all(v is not None for v in pss) else None,
        "agents_dropped": len(dropped),
        "drop_detection_s_max": _drop_detection_s_max(out_dir, dropped),
        "agents_rejoined": len(agg.get("rejoined", [])),
        **_rejoin_latency(out_dir, agg.get("rejoined", [])),
        **_deadline_cuts(records),
        "iteration_breakdown_ms": iteration_breakdown_ms(agg, [*hosts, *lone]),
        "step_breakdown_ms": step_breakdown_ms(summary, records, [*hosts, *lone]),
        "admm_steps_skipped": len(agg.get("skipped_steps", [])),
    })
    return merged.to_json_dict()
