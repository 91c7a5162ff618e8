"""The aggregator's side of ADMM (docs/design.md §5): sharing z-update, consensus mean, stopping.

The aggregator owns (z_1..z_N, m). With the agents' states s_i = z_i + u_i it needs only two
sums per iteration: Σ α_i s_P,i (a power, (M,)) and Σ s_m,i ((M,)). The z-update of the sharing
problem min q‖P_ref − Σ z_i‖² + Σ ρ_i/2 ‖z_i/α_i − s_P,i‖² has the closed form
z_i = α_i s_P,i + α_i² λ/ρ_i with the price λ = 2q (P_ref − Σ α s_P) / (1 + 2q Σ α_i²/ρ_i),
and the consensus update is m = mean_i s_m,i. It broadcasts (λ, m, Anderson γ): O(M) numbers.

Stopping (Boyd et al. 2011 §3.3) is tested at the point (x^{k+1}, z^k, y^k) that the agents just
computed: there the aggregator's optimality holds exactly, so the primal residual x − z and
the dual residual ρ Aᵀ(x − z) certify the commands the agents hold. Beyond the paper's 64
agents the tolerances tighten by (64/N)^0.6 (:func:`tolerance_scale`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from wfdmpc.admm.anderson import GlobalMixer
from wfdmpc.admm.batch import IterateBlock
from wfdmpc.admm.messages import SQUARED_NORM_FIELDS, Broadcast, LocalIterate
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters, SolveStatus
from wfdmpc.qp.scaling import UNIT_N, UNIT_W, ScaledWeights

# The tolerances are set for the paper's farm size; a larger farm tightens them (never looser).
REFERENCE_AGENTS = 64


TOLERANCE_EXPONENT = 0.6


def tolerance_scale(n_live: int) -> float:
    """Factor on ε_abs and ε_rel for a step over ``n_live`` agents: min(1, (64 / n_live)^0.6).

    The residuals are 2-norms over all agents, so at equal per-agent accuracy they grow like
    √N, and the worst turbine's distance to the optimum with them: on the exact steps of real
    runs, the unscaled rule stopped up to 2.0e-3 (N = 256) and 1.9e-3 (N = 1024) from the
    centralized C'_T in the first steps after a cold start, against ≤ 4.5e-4 at N = 64. Scaled
    by √(64/N) (exponent 0.5) the worst turbine still drifted up with N at equal per-agent
    residuals: 8.6e-4 at 256 and 1.08e-3 at 1024 (the first warm step of the 1024 bench, at
    admm_rho_factor 0.3). The exponent 0.6 tightens a further (64/N)^0.1 (0.87 at 256, 0.76 at
    1024): replayed on the same exact steps, 7.4e-4 (N = 256, 30 steps, median iterations 24 →
    25) and 5.0e-4 (N = 1024, 8 steps, about +1.5).
    """
    return min(1.0, (REFERENCE_AGENTS / max(n_live, 1)) ** TOLERANCE_EXPONENT)


@dataclass
class AdmmStats:
    """One step's record: residual histories (solver units), restarts, stop reason."""

    iterations: int = 0
    status: SolveStatus = SolveStatus.ERROR
    selected_iteration: int = -1
    primal: list[float] = field(default_factory=list)
    dual: list[float] = field(default_factory=list)
    eps_primal: list[float] = field(default_factory=list)
    eps_dual: list[float] = field(default_factory=list)
    fixed_point: list[float] = field(default_factory=list)
    restarts: int = 0
    mean_rho: float = math.nan
    wall_s: float = 0.0


class AdmmCoordinator:
    """Aggregator of ``n_turbines`` agents; one ``begin_step`` then ``update`` until done."""

    def __init__(self, params: QPParameters, n_turbines: int,
                 settings: AdmmSettings | None = None) -> None:
        if n_turbines < 1:
            raise ValueError(f"n_turbines = {n_turbines} is out of range (allowed: ≥ 1)")
        self.params, self.n_turbines = params, n_turbines
        self.settings = settings or AdmmSettings()
        self.q = ScaledWeights.of(params).q
        self.M = params.horizon
        self.step = -1
        self.stats = AdmmStats()
        self.history: list[AdmmStats] = []

    def begin_step(self, step: int, p_ref_W: np.ndarray, live: set[int] | None = None) -> None:
        """Start step ``step`` for reference P_ref(k), k = 1..M (W), with agents ``live``."""
        p_ref_W = np.asarray(p_ref_W, dtype=float)
        if p_ref_W.shape != (self.M,) or not np.all(np.isfinite(p_ref_W)):
            raise ValueError(f"p_ref_W must be {self.M} finite values (W), got {p_ref_W.shape}")
        live = set(range(self.n_turbines)) if live is None else {int(i) for i in live}
        if not live or not live <= set(range(self.n_turbines)):
            raise ValueError(f"live = {sorted(live)} must be a non-empty subset of "
                             f"0..{self.n_turbines - 1}")
        self.step, self.live = int(step), live
        self.p_ref_MW = p_ref_W / UNIT_W
        self.mixer = GlobalMixer(self._memory(),
                                 self.settings.anderson_regularization)
        self.stats = AdmmStats()
        self.history.append(self.stats)
        self._t0 = time.perf_counter()
        self._k = -1  # last evaluated iteration
        self._best: tuple[float, int] = (math.inf, -1)
        self._best_fp = math.inf

    # -- helpers ----------------------------------------------------------------------------
    def _memory(self) -> int:
        return self.settings.anderson_memory if self.settings.acceleration == "anderson" else 0

    def _broadcast(self, state_sum: np.ndarray, gamma: np.ndarray, restart: bool) -> Broadcast:
        M = self.M
        price = 2.0 * self.q * (self.p_ref_MW - state_sum[:M]) \
            / (1.0 + 2.0 * self.q * self._price_gain)
        mean = state_sum[M:] / len(self.live)
        return Broadcast(step=self.step, iteration=self._k + 1, price=price,
                         mean_force_N=mean * UNIT_N, mix=gamma, restart=restart, done=False,
                         select_iteration=-1)

    def _done(self, status: SolveStatus, select: int) -> Broadcast:
        self.stats.status, self.stats.selected_iteration = status, select
        self.stats.wall_s = time.perf_counter() - self._t0
        return Broadcast(step=self.step, iteration=self._k + 1, price=np.zeros(self.M),
                         mean_force_N=np.zeros(self.M), mix=np.zeros(0), restart=False,
                         done=True, select_iteration=select)

    def _check(self, blocks: list[IterateBlock]) -> None:
        """The blocks must hold every live turbine's iterate of this iteration, once each."""
        turbines = np.concatenate([b.turbines for b in blocks]) if blocks else np.zeros(0, int)
        got = set(turbines.tolist())
        if missing := self.live - got:
            raise ValueError(f"no iterate from live turbines {sorted(missing)}")
        if got - self.live or turbines.size != len(self.live):
            raise ValueError(f"iterates of turbines {sorted(got - self.live)} outside the live "
                             "set, or a live turbine's twice")
        evaluated = blocks[0].evaluated
        for b in blocks:
            if b.evaluated != evaluated:
                raise ValueError("mixed initial and evaluated iterates")
            if b.step != self.step or b.iteration != self._k + (1 if b.evaluated else 0):
                raise ValueError(f"iterates of turbines {b.turbines[:5].tolist()} (step "
                                 f"{b.step}, iteration {b.iteration}) do not match step "
                                 f"{self.step}, iteration {self._k + 1}")
            if b.gram_row.shape[1] != blocks[0].gram_row.shape[1]:
                raise ValueError("Anderson Gram rows of two lengths")

    # -- the iteration ----------------------------------------------------------------------
    def abort(self, status: SolveStatus = SolveStatus.TIME_LIMIT) -> Broadcast:
        """End the step now (e.g. an agent fell silent): 'done', selecting the best iterate so
        far (−1 if none was evaluated: the agents then hold their last command)."""
        return self._done(status, self._best[1])

    def update(self, iterates: dict[int, LocalIterate]) -> Broadcast:
        """Consume the live agents' iterates, return the next broadcast (or a 'done' one)."""
        if missing := self.live - set(iterates):
            raise ValueError(f"no iterate from live turbines {sorted(missing)}")
        its = [iterates[i] for i in sorted(self.live)]  # a non-live turbine's is ignored
        for i, it in zip(sorted(self.live), its, strict=True):
            if it.turbine != i or it.step != self.step or it.iteration != self._k + (
                    1 if it.evaluated else 0):
                raise ValueError(f"iterate of turbine {it.turbine} (step {it.step}, iteration "
                                 f"{it.iteration}) does not match turbine {i}, step "
                                 f"{self.step}, iteration {self._k + 1}")
        if any(it.evaluated != its[0].evaluated for it in its):
            raise ValueError("mixed initial and evaluated iterates")
        return self.update_blocks([IterateBlock.of_iterates(its)])

    def update_blocks(self, blocks: list[IterateBlock]) -> Broadcast:
        """:meth:`update` for iterates that come as blocks (an agent host's batch, or one
        agent's): together they hold every live turbine's iterate once. The sums the
        aggregator needs are taken over the blocks' rows at once."""
        self._check(blocks)
        s_set, M = self.settings, self.M
        total = lambda name: sum(getattr(b, name).sum(axis=0) for b in blocks)  # noqa: E731
        T_sum = np.concatenate([total("state_power_W") / UNIT_W,
                                total("state_force_N") / UNIT_N])
        gains = total("gains")  # Σ α_i (W), Σ α_i²/ρ_i
        self._price_gain = float(gains[1])
        if not blocks[0].evaluated:
            self.mixer.reset(T_sum)
            # ρ_i = α_i²/(α_i²/ρ_i); a turbine estimated at U = 0 (α = 0) carries no ρ here
            g = np.concatenate([b.gains for b in blocks])
            has_rho = g[:, 1] > 0
            rhos = (g[has_rho, 0] / UNIT_W) ** 2 / g[has_rho, 1]
            self.stats.mean_rho = float(np.mean(rhos)) if rhos.size else math.nan
            return self._broadcast(T_sum, np.zeros(0), restart=False)
        self._k += 1
        k, st = self._k, self.stats
        st.iterations = k + 1
        row, rhs = total("gram_row"), total("gram_rhs")
        self.mixer.push(T_sum, np.asarray(row, dtype=float))
        n_live = len(self.live)
        p = n = 2 * M * n_live
        # Σ over agents of each squared norm (solver units)
        sq = dict(zip(SQUARED_NORM_FIELDS, total("squared_norms").tolist(), strict=True))
        r, d = math.sqrt(sq["residual_sq"]), math.sqrt(sq["dual_sq"])
        tight = tolerance_scale(n_live)
        eps_p = tight * (math.sqrt(p) * s_set.eps_abs
                         + s_set.eps_rel * math.sqrt(max(sq["x_sq"], sq["z_sq"])))
        eps_d = tight * (math.sqrt(n) * s_set.eps_abs
                         + s_set.eps_rel * math.sqrt(sq["dual_var_sq"]))
        fp = math.sqrt(sq["fixed_point_sq"])
        st.primal.append(r)
        st.dual.append(d)
        st.eps_primal.append(eps_p)
        st.eps_dual.append(eps_d)
        st.fixed_point.append(fp)
        score = max(r / max(eps_p, 1e-300), d / max(eps_d, 1e-300))
        if score < self._best[0]:
            self._best = (score, k)
        if r <= eps_p and d <= eps_d:
            return self._done(SolveStatus.OPTIMAL, k)
        if k + 1 >= s_set.max_iterations:
            return self._done(SolveStatus.MAX_ITERATIONS, self._best[1])
        if time.perf_counter() - self._t0 >= s_set.max_wall_s:
            return self._done(SolveStatus.TIME_LIMIT, self._best[1])
        restart = fp > s_set.safeguard * self._best_fp
        self._best_fp = min(self._best_fp, fp)
        if restart:
            # the accelerated point went bad: forget the secants, take a plain ADMM step
            self.mixer.clear()
            st.restarts += 1
            gamma = np.zeros(0)
        elif s_set.acceleration == "anderson":
            gamma = self.mixer.coefficients(np.asarray(rhs, dtype=float))
        else:
            gamma = np.zeros(0)
        return self._broadcast(self.mixer.mix(gamma), gamma, restart=restart)
