"""The turbine agent: one OS process per turbine (docs/design.md §5, §6).

Per control step: its measurement arrives → its Kalman filter updates (U, ĉ(0)) → it publishes
the QP data it will use (for the aggregator's verification) and its start-of-step ADMM state →
it answers every ADMM broadcast with a local solve → on the final broadcast it sends its power
setpoint P_i* to the plant. The local QP is set up once per step and only its linear term changes
between iterations.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.admm.wire import RESTART_STEP, broadcast_from_bus, iterate_to_bus
from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.schema import AdmmBroadcast, Command, Control, Measurement, Setpoint, StepData
from wfdmpc.control.observer import estimator_settings, readings_for
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.estimator import TurbineEstimator
from wfdmpc.launch.role import (
    RoleContext,
    StopFlag,
    add_role_arguments,
    agent_role_name,
    is_launcher_gone,
    role_context,
    turbine_index,
    write_role_report,
)

POLL_S = 0.5


class TurbineAgent:
    """The agent's logic, driven by bus messages (no I/O of its own)."""

    def __init__(self, ctx: RoleContext, turbine: int) -> None:
        n = ctx.n_turbines
        if not 0 <= turbine < n:
            raise ValueError(f"turbine index {turbine} is out of range (allowed: 0..{n - 1})")
        self.ctx, self.turbine = ctx, turbine
        self.params = qp_parameters(ctx.scenario)
        self.estimator_settings = estimator_settings(ctx.scenario)
        self.setpoint_form = ctx.scenario.control.setpoint
        self.admm = AdmmAgent(self.params, turbine, n,
                              AdmmSettings.of(ctx.scenario.distributed.admm))
        self.estimator: TurbineEstimator | None = None
        self.step: int | None = None
        self.time_s = 0.0
        self.U_mps = self.ct_filtered = self.ct_prev = float("nan")
        self.steps_done = 0
        self.iterations = 0
        self.estimates_rejected = 0

    def on_measurement(self, m: Measurement) -> list[tuple[str, object]]:
        """Filter the new readings and open the step's ADMM; returns messages to publish."""
        keys, p = self.ctx.keys, self.params
        if self.estimator is None:
            self.estimator = TurbineEstimator(p, self.estimator_settings,
                                              U0=max(m.U_disk_mps, 0.5), ct0=m.ct_applied)
            self.ct_prev = float(m.ct_command)
        est = self.estimator.step(m.ct_command, **readings_for(
            self.estimator_settings, m.power_W, m.thrust_N, m.ct_applied, m.U_disk_mps))
        self.estimates_rejected += int(est.rejected)
        self.U_mps = max(float(est.U_mps), 0.0)
        self.ct_filtered = float(np.clip(est.ct_filtered, p.ct_min, p.ct_max))
        self.step, self.time_s = m.step, m.time_s
        first = self.admm.begin_step(m.step, self.U_mps, self.ct_filtered, self.ct_prev)
        return [
            (keys.step_data(self.turbine), StepData(
                step=m.step, time_s=m.time_s, turbine=self.turbine, U_mps=self.U_mps,
                ct_filtered=self.ct_filtered, ct_prev=self.ct_prev)),
            (keys.admm_iterate(self.turbine), iterate_to_bus(first, m.time_s, None)),
        ]

    def on_broadcast(self, msg: AdmmBroadcast) -> list[tuple[str, object]]:
        if self.step is None or msg.step != self.step:
            return []  # a broadcast of a step this agent is not in (late join, stale)
        keys, b = self.ctx.keys, broadcast_from_bus(msg)
        if b.select_iteration == RESTART_STEP:
            # another agent left mid-step: open the step again over the new live set
            first = self.admm.begin_step(msg.step, self.U_mps, self.ct_filtered, self.ct_prev)
            return [(keys.admm_iterate(self.turbine), iterate_to_bus(first, self.time_s, None))]
        if b.done:
            if b.select_iteration >= 0:
                c0 = float(self.admm.finish(b)[0])
            else:  # the step was aborted before any local solve: hold the last command
                c0 = float(np.clip(self.ct_prev, self.params.ct_min, self.params.ct_max))
            p_star = float(power_setpoint_W(self.params, np.array([self.U_mps]),
                                            np.array([self.ct_filtered]), np.array([c0]),
                                            self.setpoint_form)[0])
            self.ct_prev = c0
            self.steps_done += 1
            self.step = None
            return [(keys.setpoint(self.turbine), Setpoint(
                step=msg.step, time_s=self.time_s, turbine=self.turbine,
                power_setpoint_W=max(p_star, 0.0), ct_command=c0))]
        it = self.admm.iterate(b)
        self.iterations += 1
        return [(keys.admm_iterate(self.turbine),
                 iterate_to_bus(it, self.time_s, self.admm.iteration_commands(b.iteration)))]


def run_agent(ctx: RoleContext, turbine: int) -> int:
    """Serve the agent until STOP; after a stall longer than :func:`stall_limit_s` (the process
    was frozen: the router has dropped its session for good after the lease) it opens a new
    session and rejoins at the next step, instead of staying deaf for the rest of the run."""
    agent = TurbineAgent(ctx, turbine)
    stop = StopFlag()
    keys = ctx.keys
    guard = ControlGuard(keys, ctx.scenario.controlled_steps, ctx.scenario.plant.time.h)
    errors = sessions = 0
    while True:
        sessions += 1
        with ctx.endpoint("agent", turbine) as bus:
            stalled_s, errors = _serve(ctx, agent, bus, stop, guard, errors)
            if stalled_s is None:
                write_role_report(ctx, agent_role_name(turbine), bus.counters(),
                                  turbine=turbine, steps=agent.steps_done,
                                  admm_local_solves=agent.iterations,
                                  estimates_rejected=agent.estimates_rejected,
                                  state_errors=errors, bus_sessions=sessions,
                                  **guard.report(), wall_clock_end=time.time())
                return 0
        print(f"agent WT{turbine + 1}: stalled {stalled_s:.1f} s (frozen?): the router has "
              "dropped the session; rejoining with a new one", flush=True)


def stall_limit_s(ctx: RoleContext) -> float:
    """A loop iteration longer than this means the process was stopped past its bus lease."""
    return 3.0 * ctx.bus.lease_ms / 1000.0 + POLL_S


def _serve(ctx: RoleContext, agent: TurbineAgent, bus: Endpoint, stop: StopFlag,
           guard: ControlGuard, errors: int) -> tuple[float | None, int]:
    """One bus session; returns (stall seconds, or None when the run is over; state errors)."""
    keys, turbine = ctx.keys, agent.turbine
    for sel, kind in keys.subscriptions("agent", (turbine,)):
        bus.subscribe(sel, kind)
    bus.announce()
    print(f"agent WT{turbine + 1}: on the bus as farm '{keys.farm}'; waiting for its "
          "measurements and the aggregator's broadcasts", flush=True)
    limit_s, last = stall_limit_s(ctx), time.monotonic()
    while not stop:
        event = bus.recv(timeout_s=POLL_S)
        now = time.monotonic()
        if now - last > limit_s:
            return now - last, errors
        last = now
        if event is None:
            continue
        if is_launcher_gone(event, ctx):
            print(f"agent WT{turbine + 1}: the launcher left; stopping", flush=True)
            break
        if not isinstance(event, Received):
            continue
        msg = event.message
        if isinstance(msg, Control):
            if guard.admit(event.key, msg) and msg.command is Command.STOP:
                # the run is over (plant/end) or aborted (control)
                print(f"agent WT{turbine + 1}: STOP after {agent.steps_done} steps", flush=True)
                break
            continue
        try:
            if isinstance(msg, Measurement) and msg.turbine == turbine:
                guard.seen(msg.step)
                out = agent.on_measurement(msg)
            elif isinstance(msg, AdmmBroadcast):
                out = agent.on_broadcast(msg)
            else:
                continue
        except ValueError as exc:  # a message that does not fit this agent's state
            errors += 1
            print(f"agent WT{turbine + 1}: dropped {type(msg).__name__}: {exc}", flush=True)
            continue
        for key, message in out:
            bus.publish(key, message)
    return None, errors


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("agent", help="run one turbine agent (Kalman filter + ADMM) on the bus")
    p.add_argument("--turbine", type=int, required=True, metavar="NUMBER",
                   help="the turbine this agent controls, counted from 1 as in the paper "
                   "(WT1 = 1)")
    add_role_arguments(p)
    p.set_defaults(func=_run_from_args)


def _run_from_args(args: argparse.Namespace) -> int:
    ctx = role_context(args)
    return run_agent(ctx, turbine_index(args.turbine, ctx.n_turbines))
