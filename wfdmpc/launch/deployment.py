"""The launcher: a whole distributed deployment from one scenario, and nothing left behind.

Starts a Zenoh router and the roles — plant, reference, aggregator and one agent per turbine —
each a fresh interpreter (``python -m wfdmpc ROLE``), waits for every liveliness token, starts
the run, injects the planned faults, and on the plant's STOP (or a crash, or Ctrl-C) stops every
process and merges the roles' results into ``summary.json``. Logs go to ``DIR/logs/``.
"""

from __future__ import annotations

import json
import signal
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wfdmpc.bus.codec import Limits
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import FAULT_CODES, Command, Control, FaultEvent
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.config import Scenario, scenario_to_toml
from wfdmpc.io.progress import StepsBar
from wfdmpc.io.provenance import provenance
from wfdmpc.io.run_summary import RunSummary, read_summary, utc_now
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch.faults import Fault
from wfdmpc.launch.role import DEFAULT_FARM, LAUNCHER_ID, agent_role_name
from wfdmpc.launch.supervisor import ProcessGroup

ROUTER_WAIT_S = 60.0  # a secure router on a loaded 2-core machine took over 20 s to listen
ACL_DENIAL_LOG = "acl-denials.jsonl"  # under DIR/logs/: what the secure router refused
SHUTDOWN_WAIT_S = 30.0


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
    def loopback(cls) -> DeploymentBus:
        """A plain-TCP router on a free loopback port (the default)."""
        port = free_loopback_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        return cls(router_args=("router", "--listen", endpoint), port=port, connect=endpoint,
                   launcher=BusSettings(mode="client", connect=(endpoint,)))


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
    """Run ``scenario`` with one process per role; return the merged summary.

    ``on_start(bus)`` is called with the launcher's own bus endpoint right after the run
    starts (tests use it to put hostile messages on the roles' keys). ``bus_plan`` says how the
    processes connect (default: a plain router on loopback). ``monitor``: also start the web
    monitor role (its URL is printed once it serves). With ``progress``, start-up says what it
    waits for ("agents up 37/64").
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in ("verification.jsonl",):
        (out_dir / stale).unlink(missing_ok=True)
    scenario_path = out_dir / "scenario.toml"
    scenario_path.write_text(scenario_to_toml(scenario))
    # fill the spin-up and warm-up caches once, before the roles read them
    starting_state(scenario, on_progress=StepsBar(f"{scenario.name} spin-up", progress))
    n = scenario.plant.turbines.count
    plan = bus_plan or DeploymentBus.loopback()
    common = ["--scenario", str(scenario_path), "--connect", plan.connect, "--farm", farm,
              "--run-dir", str(out_dir), "--follow-launcher"]

    def args_of(name: str, role: list[str]) -> list[str]:
        return [*role, *common, *plan.role_args(name)]

    faults = sorted(faults or [])
    wall0 = time.perf_counter()
    started_utc = utc_now()
    status = "failed"
    with ProcessGroup(out_dir / "logs") as group:
        deny_log = ["--deny-log", str(out_dir / "logs" / ACL_DENIAL_LOG)] if plan.acl else []
        group.start("router", [*plan.router_args, *deny_log])
        _wait_port(plan.port, ROUTER_WAIT_S, group)
        bus = _launcher_endpoint(scenario, plan.launcher, farm)
        try:
            group.start("plant", args_of("plant", ["plant", "serve"]))
            group.start("reference", args_of("reference", ["reference"]))
            group.start("aggregator", args_of("aggregator", ["aggregator"]))
            for i in range(n):
                name = agent_role_name(i)
                group.start(name, args_of(name, ["agent", "--turbine", str(i + 1)]))
            if monitor is not None:
                group.start("monitor", args_of("monitor", [
                    "monitor", "--port", str(monitor.port), "--bind", monitor.bind]))
            _wait_tokens(bus, group, n, scenario.distributed.startup_timeout_s, progress)
            if monitor is not None:  # it holds no token (it publishes nothing): its port says
                _wait_port(monitor.port, scenario.distributed.startup_timeout_s, group)
                print(f"monitor: {monitor.url}", flush=True)
            status = _drive(bus, group, scenario, faults, args_of, progress, on_start)
        finally:
            bus.close()  # roles that follow the launcher see its token go and exit
            group.wait([r for r in group.roles if r != "router"], SHUTDOWN_WAIT_S)
    summary = merge_results(out_dir, n, time.perf_counter() - wall0, status,
                            started_utc=started_utc)
    write_json_atomic(out_dir / "summary.json", summary)
    return summary


def _launcher_endpoint(scenario: Scenario, settings: BusSettings, farm: str):
    keys = FarmKeys(farm)
    bus = Endpoint(settings, keys, "launcher",
                   LAUNCHER_ID, Limits(scenario.plant.turbines.count, scenario.control.horizon))
    for sel, kind in keys.subscriptions("launcher"):
        bus.subscribe(sel, kind)
    return bus


def _wait_tokens(bus, group: ProcessGroup, n: int, timeout_s: float,
                 progress: bool = False) -> None:
    need = {("plant", "0"), ("reference", "0"), ("aggregator", "0")}
    need |= {("agent", str(i)) for i in range(n)}
    deadline = time.monotonic() + timeout_s
    shown = None
    while not need <= bus.alive_peers():
        if progress and (line := startup_line(need, bus.alive_peers())) != shown:
            print(f"start-up: {line}", flush=True)
            shown = line
        if crashed := group.crashed():
            names = ", ".join(r.name for r in crashed)
            raise DeploymentError(f"role(s) {names} exited during start-up; see "
                                  f"{group.log_dir}/<role>.log")
        if time.monotonic() > deadline:
            missing = sorted(f"{r}/{i}" for r, i in need - bus.alive_peers())
            raise DeploymentError(f"no liveliness token from {', '.join(missing[:10])} "
                                  f"within {timeout_s} s")
        bus.recv(timeout_s=0.2)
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


def _drive(bus, group: ProcessGroup, scenario: Scenario, faults: list[Fault],
           args_of: Callable[[str, list[str]], list[str]], progress: bool, on_start) -> str:
    """Start the run, follow the plant's steps, inject faults; returns the run status."""
    keys = bus.keys
    guard = ControlGuard(keys, scenario.controlled_steps, scenario.plant.time.h)
    bus.publish(keys.control(), Control(step=0, time_s=0.0, command=Command.START))
    if on_start is not None:
        on_start(bus)
    h = scenario.plant.time.h
    steps = scenario.controlled_steps
    bar = tqdm(total=steps, desc=f"{scenario.name} distributed", unit="step",
               disable=not progress, dynamic_ncols=True)
    pending = list(faults)
    thaw: list[tuple[int, str, int]] = []  # (step, role, turbine) to SIGCONT
    restarts: dict[int, int] = {}
    done_steps = 0
    try:
        while True:
            if crashed := [r for r in group.crashed() if r.name in ("plant", "aggregator",
                                                                    "reference", "router")]:
                raise DeploymentError(f"role {crashed[0].name} crashed; see {crashed[0].log_path}")
            if group.roles["plant"].popen.poll() is not None:
                return "complete" if done_steps >= steps else "interrupted"
            event = bus.recv(timeout_s=0.2)
            if not (isinstance(event, Received) and isinstance(event.message, Control)):
                continue
            msg = event.message
            if not guard.admit(event.key, msg):
                continue  # counted; an implausible step must not trigger a planned fault
            topic = keys.parse(event.key).topic
            if topic == "plant_end" and msg.command is Command.STOP:
                group.wait(["plant"], SHUTDOWN_WAIT_S)
                return "complete" if msg.step + 1 >= steps else "interrupted"
            if topic != "plant_step" or msg.command is not Command.STEP:
                continue
            bar.update(msg.step + 1 - done_steps)
            done_steps = msg.step + 1
            t_s = msg.step * h
            for entry in [x for x in thaw if x[0] <= msg.step]:
                group.signal(entry[1], signal.SIGCONT)
                thaw.remove(entry)
                _publish_fault(bus, "thaw", entry[2], msg.step, t_s)
                if progress:
                    bar.write(f"fault: step {msg.step}: thaw WT{entry[2] + 1}'s agent")
            while pending and pending[0].at_s <= t_s:
                f = pending.pop(0)
                _inject(f, group, args_of, restarts, thaw, h)
                _log_fault(group.log_dir, f, msg.step)
                _announce_fault(bus, f, msg.step, t_s)
                if progress:
                    bar.write(f"fault: step {msg.step}: {f.kind} WT{f.number}'s agent")
    except BaseException:
        # a crashed role or Ctrl-C: abort the run so that the others end in order
        bus.publish(keys.control(), Control(step=done_steps, time_s=done_steps * h,
                                            command=Command.STOP))
        raise
    finally:
        bar.close()


def _announce_fault(bus, f: Fault, step: int, t_s: float) -> None:
    """Publish an injected fault on ``fault`` (a monitor subscribes to it)."""
    _publish_fault(bus, f.kind, f.turbine, step, t_s, f.duration_s)


def _agent_role(group: ProcessGroup, turbine: int, restarts: dict[int, int]) -> str:
    return agent_role_name(turbine, restarts.get(turbine, 0))


def _inject(f: Fault, group: ProcessGroup, args_of: Callable[[str, list[str]], list[str]],
            restarts: dict[int, int], thaw: list[tuple[int, str, int]], h: float) -> None:
    role = _agent_role(group, f.turbine, restarts)
    if f.kind == "kill":
        group.signal(role, signal.SIGKILL)
    elif f.kind == "freeze":
        group.signal(role, signal.SIGSTOP)
        thaw.append((round((f.at_s + f.duration_s) / h), role, f.turbine))
    elif f.kind == "restart":
        if group.roles[role].alive():
            group.signal(role, signal.SIGKILL)
            group.roles[role].popen.wait(timeout=10)
        restarts[f.turbine] = restarts.get(f.turbine, 0) + 1
        group.start(_agent_role(group, f.turbine, restarts),
                    args_of(agent_role_name(f.turbine), ["agent", "--turbine", str(f.number)]))


def _publish_fault(bus, kind: str, turbine: int, step: int, time_s: float,
                   duration_s: float = 0.0) -> None:
    """FAULT_EVENT on the bus, so a monitor (here or on another host) sees it as it happens."""
    bus.publish(bus.keys.fault_event(), FaultEvent(
        step=step, time_s=time_s, turbine=turbine, fault=FAULT_CODES.index(kind),
        duration_s=duration_s))


def _log_fault(log_dir: Path, f: Fault, step: int) -> None:
    with open(Path(log_dir) / "faults.jsonl", "a") as fh:
        fh.write(json.dumps({"kind": f.kind, "turbine": f.number, "at_s": f.at_s,
                             "duration_s": f.duration_s, "step": step,
                             "wall_time": time.time()}) + "\n")


def _drop_detection_s_max(out_dir: Path, dropped: list[dict]) -> float | None:
    """Wall seconds from each injected kill/freeze to the aggregator's exclusion of that agent."""
    path = Path(out_dir) / "logs" / "faults.jsonl"
    if not path.exists():
        return None
    delays = []
    for line in path.read_text().splitlines():
        f = json.loads(line)
        if f["kind"] not in ("kill", "freeze"):
            continue
        after = [d["wall_time"] - f["wall_time"] for d in dropped  # log: WT number; d: index
                 if d["turbine"] + 1 == f["turbine"] and d["wall_time"] >= f["wall_time"] - 1e-3]
        delays.append(min(after) if after else float("inf"))
    return max(delays) if delays else None


def _acl_denials(out_dir: Path) -> int | None:
    """Denials the secure router logged (``logs/acl-denials.jsonl``); None: no ACL log."""
    path = Path(out_dir) / "logs" / ACL_DENIAL_LOG
    if not path.exists():
        return None
    return sum(int(json.loads(line).get("count", 1)) for line in path.read_text().splitlines()
               if line.strip())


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
        "agent_processes": len({r["pid"] for r in agents}),
        "admm_iterations_mean": float(its.mean()) if its.size else None,
        "admm_iterations_median": float(np.median(its)) if its.size else None,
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
        "acl_denials": _acl_denials(out_dir),
        "rss_MB_per_agent": float(np.median([r["peak_rss_MB"] for r in agents]))
        if agents else None,
        "pss_MB_per_agent": float(np.median([r["pss_MB"] for r in agents]))
        if agents and all(r.get("pss_MB") is not None for r in agents) else None,
        "agents_dropped": len(dropped),
        "drop_detection_s_max": _drop_detection_s_max(out_dir, dropped),
        "agents_rejoined": len(agg.get("rejoined", [])),
        "admm_steps_skipped": len(agg.get("skipped_steps", [])),
    })
    return merged.to_json_dict()
