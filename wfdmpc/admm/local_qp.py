"""One turbine's ADMM subproblem (docs/design.md §5) in solver units, solved exactly by Clarabel.

Turbine i with power gain α = κ_P U³ (MW per unit C'_T), thrust gain β = κ_F U² (MN), present
filtered C'_T ĉ0 and last command c_prev. Decision c (M,), c(k) for k = 0..M−1; the predicted
filtered C'_T x = ĉ(1..M) = g + G c with g = a^k ĉ0 and G the lag's lower-triangular matrix.

The agent minimises, over c and its copy m_i of the mean thrust,

    w_d β² ‖E x − e₁ĉ0‖² + r ‖E c − e₁c_prev‖² + w_e ‖β x − m_i‖²
      + ρ/2 ‖x − t_P‖² + ρ_m/2 ‖m_i − t_m‖²

subject to the box, the rate limit (k = 0 against c_prev) and optionally α x ≤ P_rated, where E
is the first difference, t_P (ĉ units) and t_m (MN) are the targets ADMM hands in. The power
coupling is written in ĉ units (P_i = α x): this is the per-turbine scaling of docs/design.md
§5, so one ρ fits every turbine whatever its wind speed. m_i is eliminated in closed form, leaving
a QP in M variables whose Hessian and constraints are fixed over a step; only its linear term
changes between iterations, so the solver is set up once per step and updated.

Two exact backends: DAQP (a dual active-set solver for small dense QPs; it keeps the active set
between iterations, ≈ 15 µs per solve at M = 10, optimal to machine precision) and Clarabel
(interior point, ≈ 0.1–0.2 ms, tolerances 1e-10). "auto" uses DAQP when it is installed.
"""

from __future__ import annotations

import importlib.util
from typing import Any, Literal

import clarabel
import numpy as np
import scipy.sparse as sp

from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters
from wfdmpc.qp.prediction import lag_matrices, rated_ct_bound
from wfdmpc.qp.scaling import UNIT_W, ScaledWeights, p_rated_MW


class LocalInfeasible(RuntimeError):
    """The turbine's own constraints admit no command sequence (e.g. c_prev far outside the box)."""


def _first_difference(m: int) -> np.ndarray:
    """E (M, M): (E v)(k) = v(k) − v(k−1) with v(−1) taken out (it enters through e₁)."""
    return np.eye(m) - np.eye(m, k=-1)


Backend = Literal["auto", "daqp", "clarabel"]
_NO_BOUND = 1e30  # DAQP's "no lower bound"


def resolve_backend(backend: Backend) -> str:
    """The backend "auto" stands for: DAQP if importable, else Clarabel."""
    if backend not in ("auto", "daqp", "clarabel"):
        raise ValueError(f"local QP backend = {backend!r} (allowed: 'auto', 'daqp', 'clarabel')")
    if backend == "auto":
        return "daqp" if importlib.util.find_spec("daqp") is not None else "clarabel"
    return backend


class LocalQP:
    """The agent's QP for one turbine; ``setup`` once per step, then ``solve`` per iteration."""

    def __init__(self, params: QPParameters, backend: Backend = "auto") -> None:
        self.params = params
        self.backend = resolve_backend(backend)
        self.weights = ScaledWeights.of(params)
        m = params.horizon
        a_pow, L = lag_matrices(params)
        self.a_pow = a_pow[1:]  # (M,) a^k, k = 1..M
        self.G = L[1:, :]  # (M, M) x = a_pow ĉ0 + G c
        self.Gt = np.ascontiguousarray(self.G.T)
        self.E = _first_difference(m)
        self.EG = self.E @ self.G
        # the step-independent pieces of the Hessians (a step only rescales them by β², ρ)
        self.EGtEG = self.EG.T @ self.EG
        self.EtE = self.E.T @ self.E
        self.GtG = self.G.T @ self.G
        Ginv = np.linalg.inv(self.G)
        self._curv_dyn = Ginv.T @ self.EGtEG @ Ginv  # ĉ-unit curvature of the dynamic term
        self._curv_r = Ginv.T @ self.EtE @ Ginv  # ... of the command-change term
        self._eye = np.eye(m)
        self.p_rated_MW = p_rated_MW(params)
        rows = [np.eye(m), -np.eye(m), self.E, -self.E]
        if self.p_rated_MW is not None:
            rows.append(self.G)
        self.A = sp.csc_matrix(np.vstack(rows))
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.tol_gap_abs = 1e-10
        self.settings.tol_gap_rel = 1e-10
        self.settings.tol_feas = 1e-10
        self.solver: clarabel.DefaultSolver | None = None
        self.daqp: Any = None  # daqp.Model once set up (daqp has no type information)
        self.kappa_m = 0.0
        # DAQP form: simple bounds on c, then rate rows E c and (optionally) cap rows G c
        self.A_daqp = np.vstack([self.E] + ([self.G] if self.p_rated_MW is not None else []))

    def hessians_x(self, betas_MN: np.ndarray) -> np.ndarray:
        """Curvatures (K, M, M) of the turbines' own costs as functions of x = ĉ(1..M), one
        per thrust gain β (MN) of ``betas_MN`` (K,)."""
        w = self.weights
        b2 = np.asarray(betas_MN, dtype=float)[:, None, None] ** 2
        return 2.0 * (w.w_dynamic * b2 * self._curv_dyn + w.r * self._curv_r) \
            + (2.0 * w.w_equalise * b2) * self._eye

    def setup(self, power_gain_MW: float, thrust_gain_MN: float, ct_filtered: float,
              ct_prev: float, admm_rho: float, admm_rho_m: float) -> None:
        """Build the step's Hessian and constraint bounds (solver units, see module doc)."""
        setup_rows([self], *(np.array([v], dtype=float) for v in (
            power_gain_MW, thrust_gain_MN, ct_filtered, ct_prev, admm_rho, admm_rho_m)))

    def _take_row(self, row: dict[str, np.ndarray], k: int, H: np.ndarray,
                  b: list[np.ndarray]) -> None:
        """Take row ``k`` of a :func:`setup_rows` pass as this step's QP and set its solver up."""
        self.alpha, self.beta = float(row["alpha"][k]), float(row["beta"][k])
        self.admm_rho, self.admm_rho_m = float(row["admm_rho"][k]), float(row["admm_rho_m"][k])
        self.kappa_m, self.lin_m = float(row["kappa_m"][k]), float(row["lin_m"][k])
        self.m_x, self.m_t = float(row["m_x"][k]), float(row["m_t"][k])
        self.g, self.h0 = row["g"][k], row["h0"][k]
        if self.backend == "daqp":
            self._setup_daqp(H, b)
            return
        P = sp.csc_matrix(np.triu(H))
        cones = [clarabel.NonnegativeConeT(self.A.shape[0])]
        self.solver = clarabel.DefaultSolver(P, self.h0, self.A, np.concatenate(b), cones,
                                             self.settings)

    def _setup_daqp(self, H: np.ndarray, b: list[np.ndarray]) -> None:
        import daqp  # optional dependency, see resolve_backend

        upper = [b[0], b[2]] + ([b[4]] if self.p_rated_MW is not None else [])
        lower = [-b[1], -b[3]] + ([np.full(self.G.shape[0], -_NO_BOUND)]
                                  if self.p_rated_MW is not None else [])
        self._daqp_bounds = (np.concatenate(upper), np.concatenate(lower))
        if self.daqp is not None:
            # a new step: same sizes, new data; the model keeps its memory and starts from
            # the last step's active set (the optimum it finds is the same: H is definite)
            if self.daqp.update(H=H, f=self.h0, bupper=self._daqp_bounds[0],
                                blower=self._daqp_bounds[1]) >= 0:
                return
        self.daqp = daqp.Model()
        # exact active-set solve: no proximal regularisation (H is positive definite, r > 0),
        # constraint tolerance far below the 1e-3 C'_T the verification allows
        self.daqp.settings = {"eps_prox": 0.0, "primal_tol": 1e-10}
        self.daqp.setup(H, self.h0, self.A_daqp, *self._daqp_bounds)

    def linear_term(self, target_x: np.ndarray, target_m_MN: np.ndarray) -> np.ndarray:
        """The QP's linear term (M,) for targets t_P (ĉ, (M,)) and t_m (MN, (M,))."""
        return self.h0 - self.Gt @ (self.admm_rho * target_x + self.lin_m * target_m_MN)

    def solve_commands(self, lin: np.ndarray) -> np.ndarray:
        """The minimising commands c (M,) for the linear term ``lin`` (M,) of this step."""
        if self.daqp is not None:
            self.daqp.update(f=lin)
            c, _, exitflag, _ = self.daqp.solve()
            if exitflag != 1:
                raise LocalInfeasible(f"local QP (DAQP) exit flag {exitflag}")
            return np.asarray(c, dtype=float)
        if self.solver is None:
            raise RuntimeError("LocalQP.solve called before setup")
        self.solver.update(q=lin)
        sol = self.solver.solve()
        status = str(sol.status)
        if status not in ("Solved", "AlmostSolved"):
            raise LocalInfeasible(f"local QP status {status}")
        return np.asarray(sol.x, dtype=float)

    def solve(self, target_x: np.ndarray, target_m_MN: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Minimise for targets t_P (ĉ, (M,)) and t_m (MN, (M,)).

        Returns c (M,), x = ĉ(1..M) (M,) and the mean-thrust copy m_i (MN, (M,)).
        """
        c = self.solve_commands(self.linear_term(target_x, target_m_MN))
        x = self.g + self.G @ c
        # m_i = (2 w_e β x + ρ_m t_m)/(2 w_e + ρ_m); the target itself when w_e = 0
        m_i = self.m_x * x + self.m_t * target_m_MN
        return c, x, m_i


def setup_rows(qps: list[LocalQP], power_gain_MW: np.ndarray, thrust_gain_MN: np.ndarray,
               ct_filtered: np.ndarray, ct_prev: np.ndarray, admm_rho: np.ndarray,
               admm_rho_m: np.ndarray) -> None:
    """Set the step's QP up for each of ``qps`` (one turbine each, all of the same
    parameters) from its row of the arrays, shape (K,) each (α in MW, β in MN): the Hessians
    and bounds of all of them in one numpy pass (an agent host's step start), then each
    turbine's own solver. ``LocalQP.setup`` is this with K = 1."""
    qp0 = qps[0]
    p, w = qp0.params, qp0.weights
    if any(q.params is not p and q.params != p for q in qps):
        raise ValueError("setup_rows needs local QPs of one set of QP parameters")
    alpha, beta, c0, c_prev, rho, rho_m = (np.asarray(v, dtype=float) for v in (
        power_gain_MW, thrust_gain_MN, ct_filtered, ct_prev, admm_rho, admm_rho_m))
    m, we = p.horizon, w.w_equalise
    b2 = beta**2
    g = c0[:, None] * qp0.a_pow  # (K, M)
    # min_m w_e‖y − m‖² + ρ_m/2‖m − t‖² = κ_m‖y − t‖², minimiser (2 w_e y + ρ_m t)/(2 w_e + ρ_m)
    kappa_m = we * rho_m / (2.0 * we + rho_m) if we > 0 else np.zeros_like(rho_m)
    col = lambda v: v[:, None, None]  # noqa: E731
    H = 2.0 * (col(w.w_dynamic * b2) * qp0.EGtEG + w.r * qp0.EtE
               + col(kappa_m * b2) * qp0.GtG) + col(rho) * qp0.GtG
    e1 = np.zeros(m)
    e1[0] = 1.0
    dyn_off = g @ qp0.E.T - c0[:, None] * e1  # E g − e₁ĉ0 per row
    h0 = ((2.0 * w.w_dynamic * b2)[:, None] * (dyn_off @ qp0.EG)
          - (2.0 * w.r * c_prev)[:, None] * (e1 @ qp0.E)
          + (2.0 * kappa_m * b2 + rho)[:, None] * (g @ qp0.G))
    row = {"alpha": alpha, "beta": beta, "admm_rho": rho, "admm_rho_m": rho_m,
           "kappa_m": kappa_m, "g": g, "h0": h0,
           # solve's linear term: h0 − Gᵀ(ρ t_P + 2 κ_m β t_m)
           "lin_m": 2.0 * kappa_m * beta,
           "m_x": 2.0 * we * beta / (2.0 * we + rho_m) if we > 0 else np.zeros_like(beta),
           "m_t": rho_m / (2.0 * we + rho_m) if we > 0 else np.ones_like(beta)}
    rate = np.full(m, p.dct_max)
    upper, lower = np.full(m, p.ct_max), np.full(m, -p.ct_min)
    rate_up = rate + c_prev[:, None] * e1
    rate_down = rate - c_prev[:, None] * e1
    cap = None
    if qp0.p_rated_MW is not None:  # the shared, always-feasible form of the cap
        bounds = rated_ct_bound(p, alpha * UNIT_W, c0, c_prev)
        assert bounds is not None  # params carry the cap
        cap = np.minimum(bounds, 1e6) - g
    for k, qp in enumerate(qps):
        b = [upper, lower, rate_up[k], rate_down[k]] + ([] if cap is None else [cap[k]])
        qp._take_row(row, k, H[k], b)


def own_rhos(qp: LocalQP, thrust_gains_MN: np.ndarray) -> np.ndarray:
    """Each turbine's own ρ (K,) from its local curvature: the geometric mean of the extreme
    eigenvalues of its own Hessian in ĉ units (≥ 1e-9), for thrust gains β (MN) (K,)."""
    ev = np.linalg.eigvalsh(qp.hessians_x(np.asarray(thrust_gains_MN, dtype=float)))
    return np.maximum(np.sqrt(np.maximum(ev[:, 0], 1e-12) * ev[:, -1]), 1e-9)


def mean_force_penalty(params: QPParameters, settings: AdmmSettings) -> float:
    """ρ_m (MN⁻²) = admm_rho_m_factor · 2 w_e; 1 when w_e = 0 (the consensus then carries no
    cost)."""
    we = ScaledWeights.of(params).w_equalise
    return settings.admm_rho_m_factor * 2.0 * we if we > 0 else 1.0
