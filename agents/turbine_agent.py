"""The turbine agent's logic (docs/design.md §5, §6); the process that runs it is
``agents.agent_host`` (one agent per process, or many per host).

Per control step: its measurement arrives → its Kalman filter updates (U, ĉ(0)) → it publishes
the QP data it will use (for the aggregator's verification) and its start-of-step ADMM state →
it answers every ADMM broadcast with a local solve → on the final broadcast it sends its power
setpoint P_i* to the plant. The local QP is set up once per step and only its linear term changes
between iterations.
"""

from __future__ import annotations

import numpy as np

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.messages import Broadcast, LocalIterate
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.admm.wire import RESTART_STEP, broadcast_from_bus, iterate_to_bus
from wfdmpc.bus.schema import AdmmBroadcast, Measurement, Setpoint, StepData
from wfdmpc.closedloop.warmup_cache import restore_estimator
from wfdmpc.control.filter_settings import estimator_settings, readings_for
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.estimator import TurbineEstimator
from wfdmpc.launch.role import RoleContext


class TurbineAgent:
    """The agent's logic, driven by bus messages (no I/O of its own)."""

    def __init__(self, ctx: RoleContext, turbine: int) -> None:
        n = ctx.n_turbines
        if not 0 <= turbine < n:
            raise ValueError(f"--turbine {turbine} is out of range (allowed: 0..{n - 1})")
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
        self.last_measured_step: int | None = None
        self.filter_restarts = 0  # filters started again from a reading after missed steps

    def on_measurement(self, m: Measurement) -> list[tuple[str, object]]:
        """Filter the new readings and open the step's ADMM; returns messages to publish."""
        self.observe(m)
        return self.opened(m, self.admm.begin_step(m.step, self.U_mps, self.ct_filtered,
                                                   self.ct_prev))

    def observe(self, m: Measurement) -> None:
        """Filter the new readings: the step's U, ĉ(0) and c(−1) for the step's QP (an agent
        host then opens the steps of all its agents at once, see ``AdmmAgent.begin_steps``)."""
        p = self.params
        missed = self.last_measured_step is not None and m.step > self.last_measured_step + 1
        if self.estimator is None or missed:
            # a filter that slept through steps (a frozen or stalled agent) or that starts in
            # the middle of a run (a restarted one) starts again from this reading: its old
            # state, or the run start's snapshot, is far from the flow now (in the soak, such
            # agents planned from stale speeds and were excluded as liars)
            self.estimator = TurbineEstimator(p, self.estimator_settings,
                                              U0=max(m.U_disk_mps, 0.5), ct0=m.ct_applied)
            if m.step == 0:  # the paper's protocol: continue from the common warm-up's filter
                restore_estimator(self.ctx.scenario, self.turbine, self.estimator)
            else:
                self.filter_restarts += 1
        self.last_measured_step = m.step
        # the rate limit's base is the command the plant holds: the agent's own last command
        # when its setpoint was applied, the older one when it was not (dropped mid-step)
        self.ct_prev = float(m.ct_held)
        est = self.estimator.step(m.ct_command, **readings_for(
            self.estimator_settings, m.power_W, m.thrust_N, m.ct_applied, m.U_disk_mps))
        self.estimates_rejected += int(est.rejected)
        self.U_mps = max(float(est.U_mps), 0.0)
        self.ct_filtered = float(np.clip(est.ct_filtered, p.ct_min, p.ct_max))
        self.step, self.time_s = m.step, m.time_s

    def opened(self, m: Measurement, first: LocalIterate) -> list[tuple[str, object]]:
        """The messages that open the step: its QP data and its start-of-step ADMM state."""
        keys = self.ctx.keys
        return [
            (keys.step_data(self.turbine), StepData(
                step=m.step, time_s=m.time_s, turbine=self.turbine, U_mps=self.U_mps,
                ct_filtered=self.ct_filtered, ct_prev=self.ct_prev)),
            (keys.admm_iterate(self.turbine), iterate_to_bus(first, m.time_s, None)),
        ]

    def on_broadcast(self, msg: AdmmBroadcast, b: Broadcast | None = None
                     ) -> list[tuple[str, object]]:
        """Answer a broadcast; ``b``: its ADMM form, if the caller (a host) already made it."""
        if self.step is None or msg.step != self.step:
            return []  # a broadcast of a step this agent is not in (late join, stale)
        keys, b = self.ctx.keys, b if b is not None else broadcast_from_bus(msg)
        if b.select_iteration == RESTART_STEP:
            # another agent left mid-step: open the step again over the new live set
            first = self.admm.begin_step(msg.step, self.U_mps, self.ct_filtered, self.ct_prev)
            return [(keys.admm_iterate(self.turbine), iterate_to_bus(first, self.time_s, None))]
        if b.done:
            c0 = self.finish_command(b)
            return self.closed(msg.step, c0, float(setpoints_W([self], [c0])[0]))
        it = self.admm.iterate(b)
        self.iterations += 1
        return [(keys.admm_iterate(self.turbine),
                 iterate_to_bus(it, self.time_s, self.admm.iteration_commands(b.iteration)))]

    def finish_command(self, b: Broadcast) -> float:
        """Take the step's final broadcast ``b`` (``done``): the command c(0) the turbine gets,
        the selected iterate's (its ADMM state kept as the next step's warm start), or the
        last command held, clipped to the box, when the step was aborted before any local
        solve. ValueError if this agent has no such iterate."""
        if b.select_iteration >= 0:
            return float(self.admm.finish(b)[0])
        return float(np.clip(self.ct_prev, self.params.ct_min, self.params.ct_max))

    def closed(self, step: int, c0: float, p_star_W: float) -> list[tuple[str, object]]:
        """End step ``step`` with command ``c0`` and power setpoint ``p_star_W`` (W, from
        :func:`setpoints_W`): the setpoint message to publish."""
        self.ct_prev = c0
        self.steps_done += 1
        self.step = None
        return [(self.ctx.keys.setpoint(self.turbine), Setpoint(
            step=step, time_s=self.time_s, turbine=self.turbine,
            power_setpoint_W=max(p_star_W, 0.0), ct_command=c0))]


def setpoints_W(agents: list[TurbineAgent], commands: list[float]) -> np.ndarray:
    """The power setpoints P* (W, (K,)) of ``agents`` (one scenario) for their commands c(0):
    each from its own filtered speed and C'_T, computed in one pass (an agent host's step
    end)."""
    a0 = agents[0]
    return np.asarray(power_setpoint_W(
        a0.params, np.array([a.U_mps for a in agents]),
        np.array([a.ct_filtered for a in agents]), np.asarray(commands, dtype=float),
        a0.setpoint_form), dtype=float)
