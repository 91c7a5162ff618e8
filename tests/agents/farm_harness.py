"""The aggregator and real turbine agents in one process, every message through the real codec;
verification by the real centralized QP, its answer one step late (as the worker's arrives)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from agents.aggregator import Aggregator
from agents.turbine_agent import TurbineAgent
from agents.verifier import VerifyResult, verify
from wfdmpc.bus.codec import Limits, decode, encode
from wfdmpc.bus.endpoint import Liveness
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import Measurement, Reference, Setpoint
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.launch.role import RoleContext

N = 9
Tamper = Callable[[int, object], object]


def scenario(overrides: tuple[str, ...] = ()):
    return with_overrides(load_scenario("wfsim-9turb"),
                          ["plant.turbines.rated_power_W=5e6", *overrides])


def _ctx(overrides: tuple[str, ...] = ()):
    sc = scenario(overrides)
    return RoleContext(scenario=sc, keys=FarmKeys("t"), limits=Limits(N, sc.control.horizon),
                       bus=BusSettings(), run_dir=None, follow_launcher=False)


class Farm:
    """The aggregator and N turbine agents, every message through the codec; verification by
    the real centralized QP, its answer given to the aggregator one step late (as the worker
    process's answer arrives). ``tamper(turbine, message)``: what an attacker makes of what
    agent ``turbine`` sends (before the codec)."""

    def __init__(self, tamper: Tamper | None = None, audit_gap_ct: float | None = None,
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
        self.tamper = tamper
        self.gone: set[int] = set()  # agents whose process has left
        self.leave_mid_step: tuple[int, int, int] | None = None  # (step, iteration, turbine)
        self.ct = np.full(N, 1.6)
        self.results: dict[int, VerifyResult] = {}
        self.setpoints: dict[int, Setpoint] = {}  # each agent's last, as the plant got it
        self.solvers: dict = {}

    def submit(self, task) -> None:
        self.tasks.append(task)

    def _publish(self, key, msg) -> None:
        self.outbox.append(self._wire(msg))

    def _wire(self, msg):
        return decode(encode(msg, self.limits), self.limits)

    def _from_agent(self, i: int, msg):
        return self._wire(msg if self.tamper is None else self.tamper(i, msg))

    def verify_pending(self) -> None:
        for task in self.tasks:
            r = verify(qp_parameters(self.ctx.scenario), self.solvers, task)
            self.results[task.step] = r
            self.agg.on_verified(r)
        self.tasks = []

    def run_step(self, step: int, U: np.ndarray | None = None, p_ref: np.ndarray | None = None,
                 power_W: np.ndarray | None = None) -> None:
        """One control step: the plant measures every turbine (speeds ``U``, default a slow
        drift; ``power_W``, default the lag model's at the last commands), the agents that
        have not left (``gone``) answer, the aggregator runs the ADMM to its end; the last
        step's verification arrives meanwhile."""
        p = self.agents[0].params
        if U is None:
            U = np.linspace(6.0, 9.0, N) + 0.05 * np.sin(0.7 * step + np.arange(N))
        if p_ref is None:
            p_ref = np.full(self.M, (0.7 + 0.02 * step) * np.sum(p.kappa_P * U**3 * 2.0))
        if power_W is None:
            power_W = p.kappa_P * U**3 * self.ct
        pending, self.tasks = self.tasks, []
        for i in range(N):
            m = Measurement(step=step, time_s=float(step), turbine=i,
                            power_W=float(power_W[i]),
                            thrust_N=float(p.kappa_F * U[i]**2 * self.ct[i]),
                            ct_applied=float(self.ct[i]),
                            ct_command=float(self.ct[i]), U_disk_mps=float(U[i]),
                            ct_held=float(self.ct[i]))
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
                            self.setpoints[i] = out
                        else:
                            self.agg.on_message(self._from_agent(i, out))
        assert self.agg.last_done_step == step, "the step did not finish"
        # last step's verification arrives now, during this one
        self.tasks, new = pending, self.tasks
        self.verify_pending()
        self.tasks = new
