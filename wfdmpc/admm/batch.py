"""The ADMM iterations of K agents of one step at once: their states as the rows of arrays.

An agent host runs 32 or more whole agents in one process. Iterated one by one, an agent's
iteration is about 60 small numpy operations around a 0.5-µs local solve, so a host spent
~80 µs per agent per iteration in the interpreter (measured, 64 agents on 2 hosts: 2.6 ms of
the 5.6 ms an iteration took). Here every array operation of the iteration (docs/design.md §5)
runs once over K rows; only the local solve stays per agent, with that agent's own solver.

Each row is one agent's own state — its ADMM state s_i, its Anderson secants, its history of
iterates — and no row reads another's: the batch is K agents' arithmetic done side by side, the
same numbers the agents would compute alone (a lone agent is a batch of one, so there is one
implementation of the iteration). Rows are built from agents that have set their step up
(:meth:`wfdmpc.admm.agent.AdmmAgent.begin_step`: own ρ_i, own local QP, own warm start).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wfdmpc.admm.messages import GAIN_FIELDS, SQUARED_NORM_FIELDS, Broadcast, LocalIterate
from wfdmpc.qp.scaling import UNIT_N, UNIT_W

if TYPE_CHECKING:  # the agent builds its batch; the batch only reads the agent's step set-up
    from wfdmpc.admm.agent import AdmmAgent


@dataclass(frozen=True)
class IterateBlock:
    """K agents' iterates of one (step, iteration): row j is agent ``turbines[j]``'s
    :class:`~wfdmpc.admm.messages.LocalIterate` (same fields, same units), stacked — what a
    host's batch computes, and what the aggregator consumes a host's message as.

    turbines: (K,) int. power_W, mean_force_N, state_power_W, state_force_N, ct: (K, M)
    (power, mean force and commands NaN in a start-of-step block, ``evaluated`` False).
    gains: (K, 2), columns as :data:`GAIN_FIELDS` (α_i in W per unit C'_T, α_i²/ρ_i).
    gram_row, gram_rhs: (K, r), r ≤ memory (the same r for every row of a step).
    squared_norms: (K, 6), columns as :data:`SQUARED_NORM_FIELDS`.
    """

    step: int
    iteration: int  # −1 for start-of-step iterates, as LocalIterate.iteration
    turbines: np.ndarray
    power_W: np.ndarray
    mean_force_N: np.ndarray
    state_power_W: np.ndarray
    state_force_N: np.ndarray
    ct: np.ndarray
    gains: np.ndarray
    gram_row: np.ndarray
    gram_rhs: np.ndarray
    squared_norms: np.ndarray
    evaluated: bool = True

    def __len__(self) -> int:
        return int(self.turbines.size)

    def local_iterate(self, j: int) -> LocalIterate:
        """Row ``j`` as the agent's LocalIterate (views of the block's rows)."""
        scalars = dict(zip(GAIN_FIELDS, self.gains[j].tolist(), strict=True))
        if self.evaluated:
            scalars.update(zip(SQUARED_NORM_FIELDS, self.squared_norms[j].tolist(),
                               strict=True))
        return LocalIterate(
            step=self.step, iteration=self.iteration, turbine=int(self.turbines[j]),
            evaluated=self.evaluated, power_W=self.power_W[j],
            mean_force_N=self.mean_force_N[j], state_power_W=self.state_power_W[j],
            state_force_N=self.state_force_N[j], gram_row=self.gram_row[j],
            gram_rhs=self.gram_rhs[j], **scalars)

    def commands(self, j: int) -> np.ndarray | None:
        """Row ``j``'s commands c_i (M,) (None in a start-of-step block)."""
        return self.ct[j] if self.evaluated else None

    @classmethod
    def of_iterates(cls, its: Sequence[LocalIterate],
                    cts: Sequence[np.ndarray | None] | None = None) -> IterateBlock:
        """Stack iterates of one (step, iteration, evaluated) and their commands into a block;
        ValueError if they do not belong together (the Gram parts of two lengths included)."""
        if not its:
            raise ValueError("IterateBlock.of_iterates: no iterates")
        first = its[0]
        for it in its:
            if (it.step, it.iteration, it.evaluated) != (first.step, first.iteration,
                                                          first.evaluated):
                raise ValueError(f"iterate of turbine {it.turbine} (step {it.step}, iteration "
                                 f"{it.iteration}) does not belong with turbine "
                                 f"{first.turbine}'s (step {first.step}, iteration "
                                 f"{first.iteration})")
            if it.gram_row.size != first.gram_row.size or it.gram_rhs.size != it.gram_row.size:
                raise ValueError(f"iterate of turbine {it.turbine}: Anderson parts of "
                                 f"{it.gram_row.size} and {it.gram_rhs.size} values, turbine "
                                 f"{first.turbine}'s of {first.gram_row.size}")
        M = first.state_power_W.size
        nan = np.full(M, np.nan)
        ct = [nan if cts is None or c is None else c for c in (cts or [None] * len(its))]
        stack = lambda name: np.array([getattr(it, name) for it in its], dtype=float)  # noqa: E731
        return cls(
            step=first.step, iteration=first.iteration,
            turbines=np.array([it.turbine for it in its], dtype=int),
            power_W=stack("power_W"), mean_force_N=stack("mean_force_N"),
            state_power_W=stack("state_power_W"), state_force_N=stack("state_force_N"),
            ct=np.array(ct, dtype=float).reshape(len(its), M),
            gains=np.array([[getattr(it, n) for n in GAIN_FIELDS] for it in its], dtype=float),
            gram_row=stack("gram_row").reshape(len(its), -1),
            gram_rhs=stack("gram_rhs").reshape(len(its), -1),
            squared_norms=np.array([[getattr(it, n) for n in SQUARED_NORM_FIELDS]
                                    for it in its], dtype=float),
            evaluated=first.evaluated)

    def rows(self, idx: np.ndarray) -> IterateBlock:
        """The block of rows ``idx`` (an index array) only."""
        return IterateBlock(
            step=self.step, iteration=self.iteration, turbines=self.turbines[idx],
            power_W=self.power_W[idx], mean_force_N=self.mean_force_N[idx],
            state_power_W=self.state_power_W[idx], state_force_N=self.state_force_N[idx],
            ct=self.ct[idx], gains=self.gains[idx], gram_row=self.gram_row[idx],
            gram_rhs=self.gram_rhs[idx], squared_norms=self.squared_norms[idx],
            evaluated=self.evaluated)


class AgentBatch:
    """The iterations of a step for agents ``agents`` (all set up for one step, none iterated
    yet in it). Row j belongs to ``agents[j]``; the agents read their results back from it."""

    def __init__(self, agents: Sequence[AdmmAgent]) -> None:
        if not agents:
            raise ValueError("AgentBatch needs at least one agent")
        a0 = agents[0]
        for a in agents:
            if a.step != a0.step or a.M != a0.M or a.settings != a0.settings:
                raise ValueError(f"agent of turbine {a.turbine} (step {a.step}) cannot share a "
                                 f"batch with turbine {a0.turbine} (step {a0.step}): steps, "
                                 "horizons and ADMM settings must agree")
        self.agents = list(agents)
        self.step, self.M, self.settings = a0.step, a0.M, a0.settings
        M = self.M
        qp0 = a0.qp
        self.G, self.Gt = qp0.G, qp0.Gt  # the lag's matrices: the same for every turbine
        col = lambda values: np.array(values, dtype=float)[:, None]  # noqa: E731
        self.turbines = np.array([a.turbine for a in agents])
        self.alpha = col([a.alpha for a in agents])
        self.rho = col([a.admm_rho for a in agents])
        self.rho_m = col([a.admm_rho_m for a in agents])
        self.gains = np.array([[a.alpha * UNIT_W, a.price_gain] for a in agents])
        self.h0 = np.array([a.qp.h0 for a in agents])
        self.g = np.array([a.qp.g for a in agents])
        self.lin_m = col([a.qp.lin_m for a in agents])
        self.m_x = col([a.qp.m_x for a in agents])
        self.m_t = col([a.qp.m_t for a in agents])
        self.solvers = [a.qp.solve_commands for a in agents]
        # the Anderson inner products' weights: ρ_i on the power part, ρ_m on the mean force
        self.weight = np.concatenate([np.repeat(self.rho, M, axis=1),
                                      np.repeat(self.rho_m, M, axis=1)], axis=1)
        s = self.settings
        self.memory = s.anderson_memory if s.acceleration == "anderson" else 0
        K, n = len(agents), 2 * M
        self._dT = np.zeros((K, self.memory, n))
        self._dF = np.zeros((K, self.memory, n))
        self._wdF = np.zeros((K, self.memory, n))
        self.count = 0
        self.last_T = np.array([a.start_state for a in agents])  # plays T(s⁻¹) at the start
        self.last_F: np.ndarray | None = None
        # iteration -> (commands (K, M), state T(s) (K, 2M), aggregator point z (K, 2M))
        self.history: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.next_iteration = 0

    def __len__(self) -> int:
        return len(self.agents)

    def iterate(self, b: Broadcast) -> IterateBlock:
        """Every row: mix its state, solve its local QP against the broadcast, report."""
        if b.step != self.step:
            raise ValueError(f"broadcast for step {b.step}, agent is at step {self.step}")
        if b.done:
            raise ValueError("iterate() got a 'done' broadcast; pass it to finish()")
        M = self.M
        if b.restart:
            self.count = 0  # drop the differences; the last evaluation stays the base
        gamma = np.asarray(b.mix, dtype=float)
        if gamma.size not in (0, self.count):
            raise ValueError(f"{gamma.size} Anderson coefficients for {self.count} differences")
        S = self.last_T - np.einsum("j,kjn->kn", gamma, self._dT[:, :self.count]) \
            if gamma.size else self.last_T.copy()
        SP, Sm = S[:, :M], S[:, M:]
        m = np.asarray(b.mean_force_N, dtype=float) * (1.0 / UNIT_N)
        # the aggregator's prox at s, evaluated locally from the broadcast (sharing closed
        # form): y = s_P + (α/ρ) λ, so the scaled dual u_P = s_P − y is −(α/ρ) λ
        U_P = -(self.alpha / self.rho) * np.asarray(b.price, dtype=float)
        Y = SP - U_P
        target_x, target_m = Y + Y - SP, m + m - Sm
        # the local QP's linear term h0 − Gᵀ(ρ t_P + 2 κ_m β t_m), rows at once
        lin = self.h0 - (self.rho * target_x + self.lin_m * target_m) @ self.G
        C = np.array([solve(lin[j]) for j, solve in enumerate(self.solvers)])
        X = self.g + C @ self.Gt
        Mi = self.m_x * X + self.m_t * target_m
        YM = np.concatenate([Y, np.broadcast_to(m, Y.shape)], axis=1)  # the point z
        R = np.concatenate([X, Mi], axis=1) - YM  # primal residual A x + B z
        omega = self.settings.over_relaxation
        F = R if omega == 1.0 else omega * R
        T = S + F
        row, rhs = self._push(T, F)
        self.history[b.iteration] = (C, T, YM)
        self.next_iteration = b.iteration + 1
        rho, rho_m = self.rho[:, 0], self.rho_m[:, 0]
        Gt_rP, Gt_u = R[:, :M] @ self.G, U_P @ self.G  # Gᵀ r_P, Gᵀ u_P per row
        r_m, u_m = R[:, M:], Sm - m
        sq = lambda A: np.einsum("kn,kn->k", A, A)  # noqa: E731
        norms = np.stack([
            sq(R),
            rho**2 * sq(Gt_rP) + rho_m**2 * sq(r_m),
            sq(X) + sq(Mi),
            sq(YM),
            rho**2 * sq(Gt_u) + rho_m**2 * sq(u_m),
            np.einsum("kn,kn->k", F, self.weight * F)], axis=1)
        return IterateBlock(
            step=self.step, iteration=b.iteration, turbines=self.turbines,
            power_W=(self.alpha * UNIT_W) * X, mean_force_N=Mi * UNIT_N,
            state_power_W=(self.alpha * UNIT_W) * T[:, :M], state_force_N=T[:, M:] * UNIT_N,
            ct=C, gains=self.gains, gram_row=row, gram_rhs=rhs, squared_norms=norms)

    def _push(self, T: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Record an evaluation; per row the local Gram row of the newest ΔF and ⟨ΔF_j, F⟩."""
        if self.last_F is not None and self.memory > 0:
            if self.count == self.memory:  # drop the oldest
                for buf in (self._dT, self._dF, self._wdF):
                    buf[:, :-1] = buf[:, 1:]
                self.count -= 1
            k = self.count
            self._dT[:, k] = T - self.last_T
            self._dF[:, k] = F - self.last_F
            self._wdF[:, k] = self.weight * self._dF[:, k]
            self.count += 1
        self.last_T, self.last_F = T, F
        K = T.shape[0]
        if self.count == 0:
            return np.zeros((K, 0)), np.zeros((K, 0))
        dF, wdF = self._dF[:, :self.count], self._wdF[:, :self.count]
        return (np.einsum("kjn,kn->kj", dF, wdF[:, -1]), np.einsum("kjn,kn->kj", wdF, F))

    def selected(self, iteration: int, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row ``j``'s (commands (M,), state T (2M,), aggregator point z (2M,)) of iterate
        ``iteration``; ValueError if the batch has no such iterate."""
        if iteration not in self.history:
            raise ValueError(f"no local iterate {iteration} in step {self.step}")
        C, T, YM = self.history[iteration]
        return C[j].copy(), T[j].copy(), YM[j].copy()

    def latest_iteration(self) -> int | None:
        return max(self.history) if self.history else None
