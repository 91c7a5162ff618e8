"""The plant as a bus process, the clock of a distributed run (docs/design.md §6).

Per step t: announce the step (Control STEP on ``plant/step``), publish every turbine's (noisy)
measurement, wait for the setpoints of step t — in simulation until the step's ADMM is done, in
real time (``real_time``) until ``step_timeout_s`` (a turbine with no fresh setpoint holds its last
one: counted in ``steps_missed`` when its agent is alive) —, advance the flow by h, and append the
step to ``timeseries.nc`` with the reference the reference role published for its end time (t +
1)·h: that message comes with step t + 1 (the run's last one after ``plant/end``), so each record
is written one step late; a record whose reference was lost on the bus gets the plant's own
evaluation of the same signal, counted in ``reference_rows_recomputed``. ``summary.json`` is
refreshed as the run goes, so a killed run leaves readable results up to its last completed step.
Every setpoint passes the plant's guard (:mod:`agents.setpoint_guard`) before it is applied; a STOP
on ``control`` (launcher or operator, :mod:`wfdmpc.bus.control_guard`) aborts the run, which its
summary says (``status = "aborted"``); the end of the run is announced on ``plant/end``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import deque
from pathlib import Path

import numpy as np

from agents.setpoint_guard import SetpointGuard, hold_window_steps, unseen_speed_mps
from plant.actuator import ct_from_power
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Endpoint, Liveness, Received
from wfdmpc.bus.schema import (
    AdmmDone,
    Command,
    Control,
    HostMeasurements,
    Measurement,
    Reference,
    Setpoint,
)
from wfdmpc.closedloop.flowfile import write_end_flow
from wfdmpc.closedloop.series import RUN_SERIES
from wfdmpc.closedloop.summary import run_base
from wfdmpc.closedloop.warmup import StartState, starting_state
from wfdmpc.control.filter_settings import estimator_settings
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.sensors import Sensors
from wfdmpc.io.recorder import History, RunRecorder
from wfdmpc.launch.plan import host_key_turbines, host_turbines, speaks_for
from wfdmpc.launch.role import (
    RoleContext,
    StopFlag,
    add_role_arguments,
    is_launcher_gone,
    role_context,
    write_role_report,
)
from wfdmpc.signals import GridReference

SUBSCRIBER_WAIT_S = 30.0
# how long a record waits for its reference beyond the step that brings it (it travels from
# another publisher, so it may land just after the step's setpoints)
REFERENCE_WAIT_S = 1.0


class PlantServer:
    """Steps the farm with the setpoints that arrive; owns the run's time series."""

    def __init__(self, ctx: RoleContext, bus: Endpoint, stop: StopFlag,
                 start: StartState) -> None:
        """``start``: the scenario's common start (:func:`starting_state`: spin-up, warm-up)."""
        self.ctx, self.bus, self.stop = ctx, bus, stop
        sc = ctx.scenario
        self.params = qp_parameters(sc)
        self.farm, self.available_W = start.farm, start.available_power_W
        self.n = self.farm.n_turbines
        self.h = sc.plant.time.h
        self.sensors = Sensors(sc.sensors)
        if start.sensors_state is not None:
            self.sensors.set_state(start.sensors_state)
        # The plant records the reference it receives; it evaluates the same deterministic
        # signal only for a record whose reference message was lost (counted).
        self.reference = GridReference.for_scenario(sc, self.available_W)
        self.references: dict[int, Reference] = {}  # step -> its reference, until recorded
        self.pending: tuple[int, dict] | None = None  # step t's record, waiting for t + 1's
        self.reference_rows_recomputed = 0
        # the scenario's agent hosts (as every role derives them) get their turbines'
        # measurements as one message each; the other turbines', one by one
        hosts = host_turbines(sc)
        self.host_rows = [(h, np.array(sorted(t), dtype=int)) for h, t in sorted(hosts.items())]
        self.host_ids = [rows.astype(float) for _, rows in self.host_rows]  # as on the wire
        hosted = set().union(*hosts.values()) if hosts else set()
        self.lone_turbines = [i for i in range(self.n) if i not in hosted]
        # a host's setpoints come in one message on its own key: the turbines it may speak for
        self.host_keys = host_key_turbines(sc, ctx.keys.host_setpoints)
        meas = self.farm.measure()
        self.meas = meas
        self.p_star = self.farm.kappa_P * meas.U_disk_mps**3 * meas.ct_command
        self.ct_cmd = np.asarray(meas.ct_command, dtype=float).copy()
        self.agents_alive: set[int] = set(range(self.n))
        self.steps_missed = 0
        self.setpoints_clamped = 0
        self.setpoint_bound_violations = 0  # setpoints whose claimed C'_T was out of bounds
        self.setpoint_rate_violations = 0  # ... or stepped beyond the rate limit
        self.setpoint_power_violations = 0  # ... whose P* did not fit the claim (the guard)
        self.setpoints_outside_live_set = 0  # fresh setpoints of turbines not in the ADMM
        self.setpoints_not_own_host = 0  # a host's setpoint of a turbine not its own, dropped
        # the turbines' converted C'_T steps (P*/(κ_P U³) at the true speed, clipped): what the
        # setpoints asked for and what the plant applied; they follow U³, so not the rate limit
        self.applied_ct_step_max = 0.0
        self.implied_ct_step_max = 0.0
        p = self.params
        self.guard = SetpointGuard(p.ct_min, p.ct_max, p.dct_max, p.kappa_P,
                                   sc.control.setpoint, p.lag_a,
                                   hold_window_steps(estimator_settings(sc)),
                                   unseen_speed_mps(sc.plant.site.turbulence_intensity,
                                                    sc.plant.site.u_inf))
        # the true disk speeds and applied C'_T of the latest measurements (the guard's window)
        self.seen: deque[tuple[np.ndarray, np.ndarray]] = deque(
            maxlen=self.guard.history_length)
        self.control = ControlGuard(ctx.keys, sc.controlled_steps, self.h)
        self.aborted = ""  # why the run was aborted ("" = it was not)
        self.started = False
        self.fresh: dict[int, Setpoint] = {}
        self.decided: set[int] | None = None  # the ADMM live set of this step, once announced
        self.holds: set[str] = set()  # the launcher holds the clock (a restart is starting)
        self.aggregator_gone = False

    def counters(self, history: History) -> dict[str, float | int | str]:
        """The plant's own summary fields: missed and clamped setpoints, what its guard saw,
        wall time per step; an aborted run's status and reason (they win over the recorder's
        "interrupted": the run did not stop on its own)."""
        out: dict[str, float | int | str] = {
            "steps_missed": self.steps_missed, "setpoints_clamped": self.setpoints_clamped,
            "setpoint_bound_violations": self.setpoint_bound_violations,
            "setpoint_rate_violations": self.setpoint_rate_violations,
            "setpoint_power_violations": self.setpoint_power_violations,
            "implied_ct_step_max": self.implied_ct_step_max,
            "applied_ct_step_max": self.applied_ct_step_max,
            "setpoints_outside_live_set": self.setpoints_outside_live_set,
            "setpoints_not_own_host": self.setpoints_not_own_host,
            "reference_rows_recomputed": self.reference_rows_recomputed}
        if self.aborted:
            out.update(status="aborted", aborted=self.aborted)
        if history.steps:
            step_s = history.array("solve_s")
            out["step_wall_s_median"] = float(np.median(step_s))
            out["step_wall_s_max"] = float(np.max(step_s))
        return out

    def _handle(self, event: object, step: int) -> None:
        if is_launcher_gone(event, self.ctx):
            self.stop.set()
        elif isinstance(event, Liveness) and event.role == "agent":
            try:
                i = int(event.ident)
            except ValueError:
                return
            if event.alive != (i in self.agents_alive):
                print(f"plant: step {step}: turbine {i}'s agent "
                      f"{'is back' if event.alive else 'left: its setpoint is held'}", flush=True)
            (self.agents_alive.add if event.alive else self.agents_alive.discard)(i)
        elif isinstance(event, Liveness) and event.role == "launcher" \
                and event.ident.startswith("hold-"):
            (self.holds.add if event.alive else self.holds.discard)(event.ident)
        elif isinstance(event, Liveness) and event.role == "aggregator":
            self.aggregator_gone = not event.alive
        elif isinstance(event, Received):
            m = event.message
            if isinstance(m, Setpoint) and m.step == step:
                if not speaks_for(self.host_keys, event.key, m.turbine):
                    self.setpoints_not_own_host += 1  # a host speaks for its own turbines only
                    print(f"plant: step {step}: dropped host setpoint of turbine {m.turbine}, "
                          f"which {event.key} does not hold", flush=True)
                    return
                self.fresh[m.turbine] = m
            elif isinstance(m, Reference):
                self.references[m.step] = m  # until its record is written (record_pending)
            elif isinstance(m, AdmmDone) and m.step == step:
                self.decided = {int(i) for i in m.live if 0 <= int(i) < self.n}
            elif isinstance(m, Control) and self.control.admit(event.key, m):
                if m.command is Command.STOP:
                    self.aborted = f"STOP on control at step {max(step, 0)}"
                    self.stop.set()
                elif m.command is Command.START:
                    self.started = True

    def _apply(self, fresh: dict[int, Setpoint]) -> None:
        """Admit the step's setpoints (:mod:`agents.setpoint_guard`: the claimed C'_T against
        the bounds and the rate limit from the held command, P* against the claim at the
        turbine's recent speeds) into ``p_star``, so nothing an honest agent could not have
        sent is ever applied — whatever an agent sends."""
        if not fresh:
            return
        t = self.ctx.scenario.plant.turbines
        U_seen = np.array([u for u, _ in self.seen])  # (window, N), latest last
        ct_seen = np.array([c for _, c in self.seen])
        ct_prev = np.asarray(self.meas.ct_command, dtype=float)  # the converters' last command
        asked_W = []
        for i, sp in fresh.items():
            a = self.guard.admit(sp.power_setpoint_W, sp.ct_command, float(self.ct_cmd[i]),
                                 U_seen[:, i].tolist(), ct_seen[:, i].tolist())
            self.ct_cmd[i] = a.ct
            self.setpoints_clamped += int(a.clamped)
            self.setpoint_bound_violations += int(a.bound_violation)
            self.setpoint_rate_violations += int(a.rate_violation)
            self.setpoint_power_violations += int(a.power_violation)
            asked_W.append(sp.power_setpoint_W if math.isfinite(sp.power_setpoint_W) else 0.0)
            self.p_star[i] = a.power_W
        # the C'_T steps the turbines' conversion gives (asked, and applied), all at once
        idx = np.fromiter(fresh, dtype=int)
        U = self.farm.measure().U_disk_mps[idx]  # the speeds the turbines convert P* with now
        ct_asked, ct_applied = (ct_from_power(np.asarray(P, dtype=float), U,
                                              self.guard.kappa_P, t.ct_min, t.ct_max,
                                              t.rated_power_W)
                                for P in (asked_W, self.p_star[idx]))
        self.implied_ct_step_max = max(self.implied_ct_step_max,
                                       float(np.max(np.abs(ct_asked - ct_prev[idx]))))
        self.applied_ct_step_max = max(self.applied_ct_step_max,
                                       float(np.max(np.abs(ct_applied - ct_prev[idx]))))

    def _wait_holds(self, t: int) -> None:
        """Simulation: while the launcher holds the clock (a restarted agent is starting), wait
        — bounded by ``startup_timeout_s`` — so the agent rejoins however fast the run goes."""
        deadline = time.monotonic() + self.ctx.scenario.distributed.startup_timeout_s
        while self.holds and not self.stop and time.monotonic() < deadline:
            event = self.bus.recv(timeout_s=0.2)
            if event is not None:
                self._handle(event, t)

    def step(self, t: int) -> dict:
        keys, bus = self.ctx.keys, self.bus
        d = self.ctx.scenario.distributed
        if not d.real_time:
            self._wait_holds(t)
        t0_s = t * self.h
        m = self.meas
        self.seen.append((np.asarray(m.U_disk_mps, float).copy(),
                          np.asarray(m.ct_applied, float).copy()))
        r = self.sensors.read(m.power_W, m.thrust_N, m.U_disk_mps, m.ct_applied, m.ct_command)
        cols = [np.asarray(c, dtype=float) for c in (
            r.power_W, r.thrust_N, r.ct_applied, r.ct_command, r.U_disk_mps, self.ct_cmd)]
        with bus.burst():  # the step's announcement and its measurements: one burst
            bus.publish(keys.plant_step(), Control(step=t, time_s=t0_s, command=Command.STEP))
            # an agent host's turbines in one message (one encode here, one decode there)
            for (host, rows), ids in zip(self.host_rows, self.host_ids, strict=True):
                bus.publish(keys.host_measurements(host), HostMeasurements(
                    t, t0_s, host, ids, *(c[rows] for c in cols)))
            for i in self.lone_turbines:  # a turbine whose agent is a process of its own
                bus.publish(keys.measurement(i), Measurement(
                    t, t0_s, i, *(float(c[i]) for c in cols)))
        t_pub = time.monotonic()
        # real time: a deadline per step; simulation: wait for the step's end (ADMM done, or
        # the aggregator gone), then at most step_timeout_s for the setpoints it announced
        deadline = t_pub + d.step_timeout_s if d.real_time else math.inf
        self.fresh = {}
        self.decided = None
        while not self.stop:
            if deadline == math.inf and (self.decided is not None or self.aggregator_gone):
                deadline = time.monotonic() + d.step_timeout_s
            # whom to wait for: the agents in the step's ADMM once the aggregator says so,
            # until then every agent that is alive
            owed = self.agents_alive if self.decided is None else self.decided & self.agents_alive
            waiting = owed - set(self.fresh)
            # simulation: the step ends once the aggregator has named its live set (the
            # setpoints may all be in first: their publishers race the aggregator's message)
            known = d.real_time or self.decided is not None or self.aggregator_gone
            if not waiting and known:
                break
            now = time.monotonic()
            if now >= deadline:
                break
            event = bus.recv(timeout_s=min(deadline - now, 0.5))
            if event is not None:  # and all that came with it (a host's setpoints: K rows)
                for ev in (event, *bus.drain()):
                    self._handle(ev, t)
        control_s = time.monotonic() - t_pub
        owed = self.agents_alive if self.decided is None else self.decided & self.agents_alive
        self.steps_missed += len(owed - set(self.fresh))
        # a turbine outside the step's ADMM (dropped, or excluded for lying) holds its setpoint
        live = {i: sp for i, sp in self.fresh.items() if self.decided is None or i in self.decided}
        self.setpoints_outside_live_set += len(self.fresh) - len(live)
        self._apply(live)
        tp = time.perf_counter()
        self.meas = self.farm.step_power(self.p_star)
        plant_s = time.perf_counter() - tp
        pace = t_pub + d.min_step_wall_s - time.monotonic()
        if d.real_time and pace > 0:  # real-time pacing: the wall clock gates the next step
            self.stop.wait(pace)
        return {
            "power_W": self.meas.power_W, "thrust_N": self.meas.thrust_N,
            "ct_applied": self.meas.ct_applied, "ct_command": self.ct_cmd.copy(),
            "power_setpoint_W": self.p_star.copy(), "U_disk_mps": self.meas.U_disk_mps,
            "U_est_mps": np.full(self.n, np.nan), "farm_power_W": float(np.sum(self.meas.power_W)),
            "u_inflow_mps": self.meas.u_inflow_mps, "solve_s": control_s, "plant_step_s": plant_s,
        }

    def record_pending(self, recorder: RunRecorder, wait: bool = True) -> None:
        """Write the pending record of step t with the reference received for (t + 1)·h
        (``wait``: up to REFERENCE_WAIT_S for it); lost: the plant's own evaluation, counted."""
        if self.pending is None:
            return
        t, row = self.pending
        deadline = time.monotonic() + (REFERENCE_WAIT_S if wait else 0.0)
        while t + 1 not in self.references and not self.stop and time.monotonic() < deadline:
            event = self.bus.recv(timeout_s=max(deadline - time.monotonic(), 0.0))
            if event is not None:
                self._handle(event, t)
        self.pending = None
        got = self.references.get(t + 1)
        self.references = {s: r for s, r in self.references.items() if s > t + 1}
        if got is not None:
            p_ref, p_cmd, f = got.p_ref_now_W, got.p_cmd_W, got.f_Hz
        else:
            self.reference_rows_recomputed += 1
            print(f"plant: step {t}: the reference for t = {(t + 1) * self.h:g} s did not "
                  "arrive; recording the plant's own evaluation of it", flush=True)
            ref = self.reference.at((t + 1) * self.h)
            p_ref, p_cmd, f = ref.p_ref_W, ref.p_cmd_W, ref.f_meas_Hz
        recorder.record((t + 1) * self.h, {**row, "p_ref_W": p_ref, "p_cmd_W": p_cmd,
                                           "f_Hz": f})


def run_plant_server(ctx: RoleContext, start_now: bool = False) -> int:
    if ctx.run_dir is None:
        raise SystemExit("plant serve needs --run-dir (where the time series is written)")
    run_dir = Path(ctx.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    stop = StopFlag()
    keys, sc = ctx.keys, ctx.scenario
    wall0 = time.perf_counter()
    print("plant: spinning up or loading the spun-up flow", flush=True)
    # before the bus: the farm's set-up (0.6 s of CPU, most of it the ambient field's
    # synthesis) then overlaps the other roles' start-up instead of following it while they
    # wait for the first step
    start = starting_state(sc)
    with ctx.endpoint("plant", 0) as bus:
        for sel, kind in keys.subscriptions("plant"):
            bus.subscribe(sel, kind)
        server = PlantServer(ctx, bus, stop, start)
        bus.announce()
        print(f"plant: on the bus as farm '{keys.farm}'; {server.n} turbines ready "
              f"(t = {server.farm.time_s:g} s of spin-up); waiting for the launcher's START",
              flush=True)
        # wait for the launcher's START (or start at once when run by hand with --start-now)
        while not (start_now or stop or server.started):
            event = bus.recv(timeout_s=0.5)
            if event is not None:
                server._handle(event, -1)
        for i in range(server.n):  # a measurement put before its agent subscribed is lost
            bus.wait_subscribers(keys.measurement(i), SUBSCRIBER_WAIT_S)
        print(f"plant: stepping {sc.controlled_steps} steps of {server.h:g} s", flush=True)
        base = run_base(sc, "distributed", server.n, server.available_W)
        recorder = RunRecorder(run_dir, RUN_SERIES, server.n, server.params, base,
                               extra=server.counters, wall0_s=wall0,
                               x_m=sc.plant.turbines.x, y_m=sc.plant.turbines.y)
        ended = False
        try:
            with recorder:  # stopped early (STOP, SIGTERM/SIGINT via the StopFlag): interrupted
                try:
                    for t in range(sc.controlled_steps):
                        if stop:
                            break
                        row = server.step(t)
                        server.record_pending(recorder)  # step t − 1, with step t's reference
                        server.pending = (t, row)
                    if not stop and server.pending is not None:
                        # the end: the reference role answers with the end time's reference
                        _publish_end(bus, keys, sc.controlled_steps, server.h)
                        ended = True
                        server.record_pending(recorder)
                finally:  # an interrupted run keeps its last step too
                    server.record_pending(recorder, wait=False)
            if recorder.status == "complete":
                write_end_flow(server.farm, run_dir)
        finally:
            steps = recorder.history.steps
            if not ended:
                _publish_end(bus, keys, steps, server.h)
            write_role_report(ctx, "plant", bus.counters(), steps=steps,
                              steps_missed=server.steps_missed,
                              setpoints_clamped=server.setpoints_clamped,
                              aborted=server.aborted, **server.control.report(),
                              admm_done_received=bus.counters().received[keys.admm_done()])
    return 0 if recorder.status == "complete" else 1


def _publish_end(bus: Endpoint, keys, steps: int, h: float) -> None:
    """``plant/end``: the run is over after ``steps`` steps (STOP at its last step)."""
    last = max(steps - 1, 0)
    bus.publish(keys.plant_end(), Control(step=last, time_s=last * h, command=Command.STOP))


def register_serve(actions: argparse._SubParsersAction) -> None:
    s = actions.add_parser("serve", help="run the plant as a bus process (distributed runs)")
    add_role_arguments(s)
    s.add_argument("--start-now", action="store_true",
                   help="start stepping at once instead of waiting for the launcher's START")
    s.set_defaults(func=lambda args: run_plant_server(role_context(args), args.start_now))
