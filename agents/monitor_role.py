"""The monitor role: a read-only bus process that serves the live web page of a deployment.

It subscribes to the step clock (CONTROL), every MEASUREMENT, the REFERENCE, ADMM_DONE,
VERIFICATION and FAULT_EVENT, watches the agents' liveliness tokens, and counts (without
decoding) every sample of the farm for the messages-per-second plot. It publishes nothing, not
even a liveliness token: the ``monitor`` identity of :mod:`wfdmpc.bus.topics` subscribes only.
"""

from __future__ import annotations

import time

from wfdmpc.bus.endpoint import Liveness, Received
from wfdmpc.bus.schema import (
    FAULT_CODES,
    AdmmDone,
    Command,
    Control,
    FaultEvent,
    Kind,
    Measurement,
    Reference,
    Verification,
)
from wfdmpc.config import FrequencyConfig
from wfdmpc.launch.role import RoleContext, StopFlag, is_launcher_gone
from wfdmpc.monitor.replay import layout_of
from wfdmpc.monitor.server import EXPOSED_WARNING, MonitorServer, is_loopback
from wfdmpc.monitor.state import MonitorState
from wfdmpc.signals.frequency_block import reference_power_W

MONITOR_ROLE = "monitor"  # the subscribe-only identity of wfdmpc.bus.topics / security
MONITOR_ID = "monitor"
TRAFFIC_PERIOD_S = 1.0
STATUS_PERIOD_S = 5.0  # a status line in the role log, so a long run is never silent
POLL_S = 0.1


def feed(state: MonitorState, ev: object, fc: FrequencyConfig) -> str | None:
    """Put one bus event into ``state``; returns a log line for the events a person wants to
    see (faults, agents leaving or coming back, the end of the run), else None. ``fc``: the
    frequency block's constants, for P_ref at the step's own time (eq. 5 on P_cmd, f, df/dt)."""
    if isinstance(ev, Liveness):
        if ev.role != "agent":
            return None
        try:
            i = int(ev.ident)
        except ValueError:
            return None
        state.on_liveness(i, ev.alive)
        return f"WT{i + 1} (turbine {i}) agent {'is up' if ev.alive else 'left the bus'}"
    if not isinstance(ev, Received):
        return None
    m = ev.message
    if isinstance(m, Measurement):
        state.on_measurement(m.step, m.turbine, m.power_W, m.thrust_N, m.ct_applied)
    elif isinstance(m, Control) and m.command is Command.STEP:
        state.on_step(m.step, ev.t_recv_s)
    elif isinstance(m, Control) and m.command is Command.STOP:
        state.finish()
        return f"run stopped after step {m.step}"
    elif isinstance(m, Reference):
        # the horizon holds the frequency of t0 over k = 1..M; P_ref(t0) itself is eq. 5 on the
        # signals sampled at t0, which the message carries
        state.on_reference(m.time_s, float(reference_power_W(
            m.p_cmd_W, m.f_Hz, m.dfdt_Hz_per_s, f0_Hz=fc.f0_Hz,
            K_D_W_per_Hz=fc.K_D_W_per_Hz, K_I_Ws_per_Hz=fc.K_I_Ws_per_Hz)))
    elif isinstance(m, AdmmDone):
        state.on_admm_done(m.step, m.iteration, [int(i) for i in m.live])
    elif isinstance(m, Verification):
        state.on_verification(m.step, m.iteration, m.primal_residual, m.dual_residual,
                              m.max_ct_gap, m.admm_wall_s)
    elif isinstance(m, FaultEvent):
        kind = FAULT_CODES[m.fault]
        state.on_fault(m.step, m.turbine, kind, m.duration_s)
        return f"step {m.step}: fault {kind} of WT{m.turbine + 1}'s agent (turbine {m.turbine})"
    return None


def run_monitor(ctx: RoleContext, port: int, address: str) -> int:
    """Serve the live page on ``address:port`` until stopped (or the launcher leaves, when
    following it). After the run's STOP the page stays up with the final state."""
    state = MonitorState(layout_of(ctx.scenario))
    server = MonitorServer(state, port, address, mode="live")
    if not is_loopback(address):
        print(EXPOSED_WARNING.format(address=address, port=port), flush=True)
    stop = StopFlag()
    keys = ctx.keys
    fc = ctx.scenario.reference.frequency
    with ctx.endpoint(MONITOR_ROLE, MONITOR_ID) as bus:
        for sel, kind in ((keys.control(), Kind.CONTROL), (keys.plant_step(), Kind.CONTROL),
                          (keys.plant_end(), Kind.CONTROL), (keys.measurements(), Kind.MEASUREMENT),
                          (keys.host_measurements_all(), Kind.HOST_MEASUREMENTS),
                          (keys.reference(), Kind.REFERENCE), (keys.admm_done(), Kind.ADMM_DONE),
                          (keys.verification(), Kind.VERIFICATION),
                          (keys.fault_event(), Kind.FAULT_EVENT)):
            bus.subscribe(sel, kind)
        bus.count_traffic(keys.everything())
        server.start()
        print(f"monitor: farm '{keys.farm}' ({state.layout.n} turbines) from "
              f"{', '.join(ctx.bus.connect) or 'the local bus'}; serving {server.url}",
              flush=True)
        t0 = last = last_status = time.monotonic()
        seen = bus.counters().traffic
        rate = 0.0
        try:
            while not stop:
                event = bus.recv(timeout_s=POLL_S)
                for ev in [event, *bus.drain()] if event is not None else []:
                    if is_launcher_gone(ev, ctx):
                        stop.set()
                        print("monitor: the launcher left; stopping", flush=True)
                    elif (line := feed(state, ev, fc)) is not None:
                        print(f"monitor: {line}", flush=True)
                now = time.monotonic()
                if now - last >= TRAFFIC_PERIOD_S:
                    total = bus.counters().traffic
                    rate = (total - seen) / (now - last)
                    state.on_traffic(now - t0, rate)
                    seen, last = total, now
                if now - last_status >= STATUS_PERIOD_S and state.step is not None:
                    snap = state.snapshot()
                    print(f"monitor: step {snap['step']}, {len(snap['live_agents'])}/"
                          f"{state.layout.n} agents live, {rate:.0f} bus messages/s",
                          flush=True)
                    last_status = now
        finally:
            server.stop()
    return 0
