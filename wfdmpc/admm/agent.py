"""One turbine's side of the ADMM (docs/design.md §5): local QP, own state, own Anderson memory.

The agent never sees another turbine's data: it gets the O(M) broadcast (price λ, consensus mean
m, Anderson coefficients) and answers with an O(M) ``LocalIterate``. The agent sets its step up
itself (its ρ_i, its local QP, its warm start); the iterations run in an
:class:`~wfdmpc.admm.batch.AgentBatch` — its own batch of one, or, in an agent host, one row of
the batch of the host's agents (:meth:`AdmmAgent.batched`), where its numbers are the same.
"""

from __future__ import annotations

import math

import numpy as np

from wfdmpc.admm.batch import AgentBatch
from wfdmpc.admm.local_qp import LocalQP, mean_force_penalty, own_rhos, setup_rows
from wfdmpc.admm.messages import Broadcast, LocalIterate
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters
from wfdmpc.qp.scaling import UNIT_N, UNIT_W


def _shift(v: np.ndarray) -> np.ndarray:
    """Move a horizon one step on: drop k = 1, repeat the last entry."""
    return np.concatenate([v[1:], v[-1:]])


class AdmmAgent:
    """Turbine ``turbine``'s ADMM agent for a farm of ``n_turbines`` (solver units inside)."""

    def __init__(self, params: QPParameters, turbine: int, n_turbines: int,
                 settings: AdmmSettings | None = None) -> None:
        if not 0 <= turbine < n_turbines:
            raise ValueError(f"turbine = {turbine} is out of range (allowed: 0..{n_turbines - 1})")
        self.params, self.turbine, self.n_turbines = params, turbine, n_turbines
        self.settings = settings or AdmmSettings()
        self.qp = LocalQP(params, self.settings.local_solver)
        self.M = params.horizon
        self.step = -1
        self._state: np.ndarray | None = None  # final state of the last step, for warm starts
        self._last_y: np.ndarray | None = None
        self._admm_rho_prev: float | None = None
        self._commands: np.ndarray | None = None
        self.start_state = np.zeros(2 * self.M)  # the step's start state s (s_P, s_m), (2M,)
        # the batch that iterates this agent's step, and the agent's row in it
        self.batch: AgentBatch | None = None
        self.row = 0

    # -- step start -----------------------------------------------------------------------
    def begin_step(self, step: int, U_mps: float, ct_filtered: float, ct_prev: float,
                   warm: bool = True) -> LocalIterate:
        """Set the local QP up for this step and announce the initial state (``evaluated`` False).

        The agent picks its own power penalty ρ_i (ĉ units) from its own curvature
        (``own_rhos``) times ``admm_rho_factor``, or ``admm_rho0`` when > 0;
        ρ_m = admm_rho_m_factor · 2 w_e is common to all agents. The aggregator learns α_i²/ρ_i
        from the iterate.
        """
        return AdmmAgent.begin_steps([self], [step], [U_mps], [ct_filtered], [ct_prev],
                                     warm)[0]

    @staticmethod
    def begin_steps(agents: list[AdmmAgent], steps: list[int], U_mps: list[float],
                    ct_filtered: list[float], ct_prev: list[float], warm: bool = True
                    ) -> list[LocalIterate]:
        """:meth:`begin_step` for several agents (one list entry each), their local QPs set up
        in one numpy pass (:func:`~wfdmpc.admm.local_qp.setup_rows`): an agent host's step
        start. Every agent still picks its own ρ_i and keeps its own QP and warm start; the
        numbers are those of :meth:`begin_step` (which is this with one agent) up to rounding
        (≈ 1e-15 relative: numpy's stacked products). ValueError (naming the turbine) if any
        input is out of range; then no agent is set up."""
        a0 = agents[0]
        for a in agents:  # (a host's agents share the scenario's objects: the cheap test first)
            if (a.params is not a0.params and a.params != a0.params) \
                    or (a.settings is not a0.settings and a.settings != a0.settings):
                raise ValueError(f"agent of turbine {a.turbine} cannot set up with turbine "
                                 f"{a0.turbine}: QP parameters and ADMM settings must agree")
        for a, speed, c0, c1 in zip(agents, U_mps, ct_filtered, ct_prev, strict=True):
            for name, value in (("U_mps", speed), ("ct_filtered", c0), ("ct_prev", c1)):
                if not math.isfinite(value):
                    raise ValueError(f"turbine {a.turbine}: {name} = {value!r} must be finite")
            if speed < 0:
                raise ValueError(f"turbine {a.turbine}: U_mps = {speed!r} is out of range "
                                 "(allowed: ≥ 0 m/s)")
        p, s_set = a0.params, a0.settings
        U = np.asarray(U_mps, dtype=float)
        alpha = p.kappa_P * U**3 / UNIT_W
        beta = p.kappa_F * U**2 / UNIT_N
        rho = (np.full(U.size, s_set.admm_rho0) if s_set.admm_rho0 > 0
               else s_set.admm_rho_factor * own_rhos(a0.qp, beta))
        rho_m = np.full(U.size, mean_force_penalty(p, s_set))
        setup_rows([a.qp for a in agents], alpha, beta, np.asarray(ct_filtered, dtype=float),
                   np.asarray(ct_prev, dtype=float), rho, rho_m)
        return [a._open(int(st), float(alpha[k]), float(beta[k]), float(rho[k]),
                        float(rho_m[k]), float(ct_prev[k]), warm)
                for k, (a, st) in enumerate(zip(agents, steps, strict=True))]

    def _open(self, step: int, alpha: float, beta: float, admm_rho: float, admm_rho_m: float,
              ct_prev: float, warm: bool) -> LocalIterate:
        """The step's own part after its QP is set up: ρ, warm (or cold) start, announcement."""
        p = self.params
        self.step = step
        self.alpha, self.beta = alpha, beta
        self.admm_rho, self.admm_rho_m = admm_rho, admm_rho_m
        self.price_gain = self.alpha**2 / self.admm_rho  # α²/ρ, the sharing step needs its sum
        M = self.M
        if warm and self._state is not None and self.settings.warm_start:
            sP, sm = self._state[:M].copy(), self._state[M:].copy()
            if self._admm_rho_prev is not None and self._last_y is not None \
                    and self._admm_rho_prev != self.admm_rho:
                # s = z + u with u scaled by 1/ρ: keep the unscaled dual ρu across a change of ρ
                y = self._last_y
                sP = y[:M] + (sP - y[:M]) * self._admm_rho_prev / self.admm_rho
                sm = y[M:] + (sm - y[M:]) * self._admm_rho_prev / self.admm_rho
            sP, sm = _shift(sP), _shift(sm)
        else:
            # cold: the filter's response to holding the last command, own thrust as the mean
            c_hold = float(np.clip(ct_prev, p.ct_min, p.ct_max))
            sP = self.qp.g + self.qp.G @ np.full(M, c_hold)
            sm = self.beta * sP
        self._start_from(np.concatenate([sP, sm]))
        return LocalIterate(
            step=self.step, iteration=-1, turbine=self.turbine, evaluated=False,
            power_W=np.full(M, np.nan), mean_force_N=np.full(M, np.nan),
            state_power_W=self.alpha * sP * UNIT_W, state_force_N=sm * UNIT_N,
            gain_power_W=self.alpha * UNIT_W, price_gain=self.price_gain)

    # -- one iteration ----------------------------------------------------------------------
    def iterate(self, broadcast: Broadcast) -> LocalIterate:
        """Mix the state, solve the local QP against the broadcast targets, report."""
        return self._own_batch().iterate(broadcast).local_iterate(0)

    @staticmethod
    def batched(agents: list[AdmmAgent]) -> AgentBatch:
        """One batch for ``agents`` (all set up for the same step, none iterated in it): from
        now on their iterations run as its rows (an agent host's whole step in one pass)."""
        for a in agents:
            if not a.fresh:
                raise ValueError(f"agent of turbine {a.turbine} has no fresh step to batch")
        batch = AgentBatch(agents)
        for j, a in enumerate(agents):
            a.batch, a.row = batch, j
        return batch

    @property
    def fresh(self) -> bool:
        """Set up for a step and not iterated in it yet (it may join a host's batch)."""
        return self.step >= 0 and (self.batch is None or not self.batch.history)

    def _own_batch(self) -> AgentBatch:
        if self.batch is None:
            if self.step < 0:
                raise RuntimeError("no step set up: call begin_step first")
            self.batch, self.row = AgentBatch([self]), 0  # made on first use: a host's
            # agents iterate in the host's batch and never need their own
        if len(self.batch) != 1:
            raise RuntimeError(f"turbine {self.turbine}'s agent is iterated by its host's batch")
        return self.batch

    def finish(self, broadcast: Broadcast) -> np.ndarray:
        """Accept the final broadcast: keep the selected iterate as commands and warm state."""
        if not broadcast.done:
            raise ValueError("finish() needs a broadcast with done = True")
        self._commands, self._state, self._last_y = self._selected(broadcast.select_iteration)
        self._admm_rho_prev = self.admm_rho
        return self.commands()

    def commands(self) -> np.ndarray:
        """The step's commands c_i(k), k = 0..M−1 (C'_T), shape (M,)."""
        if self._commands is None:
            last = None if self.batch is None else self.batch.latest_iteration()
            if last is None:
                raise RuntimeError("no commands yet: run the step to a 'done' broadcast")
            return self.iteration_commands(last)
        return self._commands.copy()

    def iteration_commands(self, iteration: int) -> np.ndarray:
        """Commands c_i (M,) of local iterate ``iteration`` of this step (sent for verification)."""
        return self._selected(iteration)[0]

    def _selected(self, iteration: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This agent's (commands, state T, aggregator point z) of iterate ``iteration``."""
        if self.batch is None:
            raise ValueError(f"no local iterate {iteration} in step {self.step}")
        return self.batch.selected(iteration, self.row)

    def restart_from(self, state_power_W: np.ndarray, state_force_N: np.ndarray) -> None:
        """Take a reported start-of-step state in place of this step's own (call after
        ``begin_step``): α_i s_P,i (W) and s_m,i (N), shape (M,) each, as a start-of-step
        ``LocalIterate`` carries them. The aggregator's audit (``agents.audit``) replays an agent
        from what it announced. Needs α_i > 0 (U > 0): at α_i = 0 s_P,i is not in the report."""
        if not self.alpha > 0:
            raise ValueError(f"alpha = {self.alpha!r}: a state reported at U = 0 carries no s_P")
        state = np.concatenate([np.asarray(state_power_W, dtype=float) / (self.alpha * UNIT_W),
                                np.asarray(state_force_N, dtype=float) / UNIT_N])
        if state.shape != (2 * self.M,):
            raise ValueError(f"state has {state.size} values, expected 2·M = {2 * self.M}")
        self._start_from(state)

    def _start_from(self, state: np.ndarray) -> None:
        """Start the step's iterations from ``state`` (s_P, s_m stacked, (2M,), solver units)."""
        self.start_state = np.array(state, dtype=float)
        self._commands = None
        self.batch, self.row = None, 0
