"""What goes on the wire between ADMM agents and the aggregator: plain frozen dataclasses.

Everything an agent sends per iteration is O(M) numbers (M = horizon) plus O(memory) Anderson
inner products (memory ≤ 20); everything the aggregator broadcasts is O(M) + O(memory),
whatever the number of turbines. Power and force are SI (W, N) on the wire; the solver's MW/MN
scaling is applied at the two ends.

Vocabulary (docs/design.md §5, Douglas–Rachford form of the two-block ADMM): each agent holds a
state s_i = z_i + u_i (aggregator variable plus scaled dual) for its power coupling and for its
copy of the mean thrust; the aggregator needs only the sums of α_i s_P,i (a power) and of s_m,i.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# The scalar fields of a LocalIterate (below): its two gains and its six local squared norms
# (the wire, the aggregator's checks and its audit read them by these names).
GAIN_FIELDS = ("gain_power_W", "price_gain")
SQUARED_NORM_FIELDS = ("residual_sq", "dual_sq", "x_sq", "z_sq", "dual_var_sq", "fixed_point_sq")


@dataclass(frozen=True)
class LocalIterate:
    """Agent → aggregator after one local solve (or, with ``evaluated`` False, at step start).

    power_W (M,): predicted P_i(k), k = 1..M, of the agent's current commands.
    mean_force_N (M,): the agent's copy m_i of the mean thrust F̄(k).
    state_power_W (M,): α_i s_P,i, the agent's ADMM state in power units, after this iteration.
    state_force_N (M,): s_m,i, the agent's mean-thrust state, after this iteration.
    gain_power_W: α_i = κ_P U_i³, W per unit C'_T.
    price_gain: α_i²/ρ_i in solver units (MW² ĉ²): the aggregator's sharing step needs its sum.
    gram_row (≤ memory,): local parts of the Anderson Gram row of the newest residual difference.
    gram_rhs (≤ memory,): local parts of ⟨residual differences, current residual⟩.
    residual_sq, dual_sq, x_sq, z_sq, dual_var_sq, fixed_point_sq: local squared norms of the
        primal residual, the dual residual, A x, B z, Aᵀy (Boyd §3.3) and the ρ-weighted fixed-
        point residual (solver units).
    """

    step: int
    iteration: int
    turbine: int
    evaluated: bool
    power_W: np.ndarray
    mean_force_N: np.ndarray
    state_power_W: np.ndarray
    state_force_N: np.ndarray
    gain_power_W: float
    price_gain: float
    gram_row: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gram_rhs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    residual_sq: float = 0.0
    dual_sq: float = 0.0
    x_sq: float = 0.0
    z_sq: float = 0.0
    dual_var_sq: float = 0.0
    fixed_point_sq: float = 0.0

    def size(self) -> int:
        """Numbers carried (for the O(M) message-size check)."""
        return 4 * self.power_W.size + self.gram_row.size + self.gram_rhs.size + 10


@dataclass(frozen=True)
class Broadcast:
    """Aggregator → all agents.

    price (M,): λ(k) = 2q (P_ref − Σ z), the tracking term's marginal cost, in solver cost units
        per MW (docs/design.md §5, sharing: agent i's power variable is
        z_i = α_i s_P,i + α_i² λ/ρ_i).
    mean_force_N (M,): the consensus mean thrust m(k).
    mix (≤ memory,): Anderson coefficients γ; empty for a plain ADMM step.
    restart: the agents drop their Anderson memory before mixing.
    done: stop; apply the commands of ``select_iteration``.
    """

    step: int
    iteration: int
    price: np.ndarray
    mean_force_N: np.ndarray
    mix: np.ndarray
    restart: bool
    done: bool
    select_iteration: int

    def size(self) -> int:
        """Numbers carried (for the O(M) message-size check)."""
        return self.price.size + self.mean_force_N.size + self.mix.size + 5
