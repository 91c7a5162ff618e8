"""Sparse conic form of the farm QP (docs/design.md §4): min ½xᵀPx + qᵀx, Ax + s = b, s ∈ K.

The filter states are eliminated analytically, ĉ_i(k) = a^k ĉ_i(0) + Σ_j L[k, j] c_i(j), so the
per-turbine Hessian blocks are dense M×M but turbines never couple directly. The two couplings go
through auxiliary variables instead of a dense N·M × N·M block:

- farm tracking error e(k) = P_ref(k) − Σ_i P_i(k), an equality row per k, cost q e(k)²;
- mean thrust m(k): w_e Σ_i (F_i(k) − m(k))² minimised over m equals w_e Σ_i (F_i(k) − F̄(k))²
  (the minimiser is the mean, docs/design.md §5), so m needs no constraint at all.

Decision vector x = [c (N·M, turbine-major: i·M + j), e (M), m (M, only when w_e > 0)].
The sparsity pattern depends only on (N, M, which terms are on); a step's data changes only the
values, which are produced in a fixed order so that Clarabel's in-place ``update`` applies.
Units: MW, MN, cost / 1e12 (:mod:`wfdmpc.qp.scaling`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from wfdmpc.qp.instance import QPParameters
from wfdmpc.qp.prediction import lag_matrices, rated_ct_bound
from wfdmpc.qp.scaling import UNIT_W, ScaledStep, ScaledWeights, p_rated_MW


@dataclass(frozen=True)
class ConicData:
    """Clarabel's problem data; ``P`` upper-triangular CSC, ``A`` CSC, rows: M zero, rest ≥ 0."""

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_zero: int
    n_nonneg: int
    constant: float  # J_scaled = ½xᵀPx + qᵀx + constant


class _Pattern:
    """Fixed (row, col) lists of a sparse matrix and the COO → CSC permutation of its values."""

    def __init__(self, blocks: list[tuple[np.ndarray, np.ndarray]], shape: tuple[int, int]):
        self.rows = np.concatenate([r for r, _ in blocks]).astype(np.int64)
        self.cols = np.concatenate([c for _, c in blocks]).astype(np.int64)
        self.shape = shape
        # Values 1..nnz survive the conversion (no zero dropping), so the permutation is exact.
        tag = sp.coo_matrix((np.arange(1, self.rows.size + 1, dtype=float),
                             (self.rows, self.cols)), shape=shape).tocsc()
        tag.sort_indices()
        if tag.nnz != self.rows.size:
            raise AssertionError("duplicate entries in a QP sparsity pattern")
        self.order = tag.data.astype(np.int64) - 1
        self.indices, self.indptr = tag.indices.copy(), tag.indptr.copy()

    def csc_values(self, coo_values: np.ndarray) -> np.ndarray:
        return coo_values[self.order]

    def matrix(self, coo_values: np.ndarray) -> sp.csc_matrix:
        # Built from (data, indices, indptr): explicit zeros are kept, the pattern never changes.
        return sp.csc_matrix((self.csc_values(coo_values), self.indices, self.indptr),
                             shape=self.shape)


class FarmConicForm:
    """Builds the sparsity pattern once for (params, N) and fills the values of each step."""

    def __init__(self, params: QPParameters, n_turbines: int) -> None:
        self.params, self.n = params, n_turbines
        self.w = ScaledWeights.of(params)
        self.cap_MW = p_rated_MW(params)
        n, m = n_turbines, params.horizon
        self.m = m
        a_pow, L = lag_matrices(params)
        self.a1, self.L1 = a_pow[1:], L[1:]  # ĉ(k) for k = 1..M
        D = np.eye(m) - np.eye(m, k=-1)  # c(k) − c(k−1), k = 0..M−1 (c(−1) goes to q, b)
        G = L[1:] - L[:-1]  # ĉ(k) − ĉ(k−1), k = 1..M, commanded part
        self.g0 = a_pow[1:] - a_pow[:-1]  # … and its free-response part per unit ĉ(0)
        self.use_mean = self.w.w_equalise > 0
        self.n_c = n * m
        self.i_e = self.n_c
        self.i_m = self.n_c + m
        self.n_x = self.n_c + m + (m if self.use_mean else 0)

        # Hessian pieces: per-turbine block = H_rate + gain_F² · H_load (upper triangle).
        self.tri_r, self.tri_c = np.triu_indices(m)
        self.H_rate = (2 * self.w.r * D.T @ D)[self.tri_r, self.tri_c]
        H_load = 2 * self.w.w_dynamic * G.T @ G + 2 * self.w.w_equalise * self.L1.T @ self.L1
        self.H_load = H_load[self.tri_r, self.tri_c]
        wd, we = self.w.w_dynamic, self.w.w_equalise
        self.q_load = 2 * wd * G.T @ self.g0 + 2 * we * self.L1.T @ self.a1
        self.const_load = wd * self.g0 @ self.g0 + we * self.a1 @ self.a1
        # Lower-triangle (k ≥ j) entries of L1: the forced response ĉ(k+1) ← c(j).
        self.low_k, self.low_j = np.tril_indices(m)
        self.L1_low = self.L1[self.low_k, self.low_j]
        self.D_k, self.D_j = np.nonzero(D)
        self.D_val = D[self.D_k, self.D_j]

        self.P_pattern = _Pattern(self._P_blocks(), (self.n_x, self.n_x))
        self.n_zero = m
        self.n_nonneg = (4 + (self.cap_MW is not None)) * self.n_c
        self.A_pattern = _Pattern(self._A_blocks(), (self.n_zero + self.n_nonneg, self.n_x))
        self._A_const = self._A_constant_values()

    # ---- sparsity patterns (fixed per run) --------------------------------------------------
    def _per_turbine(self, k: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offsets i·M + k and i·M + j for every turbine, turbine-major."""
        off = (np.arange(self.n) * self.m)[:, None]
        return (off + k[None, :]).ravel(), (off + j[None, :]).ravel()

    def _P_blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        m = self.m
        blocks = [self._per_turbine(self.tri_r, self.tri_c),
                  (self.i_e + np.arange(m), self.i_e + np.arange(m))]
        if self.use_mean:
            rows, _ = self._per_turbine(self.low_j, self.low_j)
            cols = np.tile(self.i_m + self.low_k, self.n)
            blocks += [(rows, cols), (self.i_m + np.arange(m), self.i_m + np.arange(m))]
        return blocks

    def _A_blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        m, n_c = self.m, self.n_c
        eye = np.arange(n_c)
        _, c_low = self._per_turbine(self.low_k, self.low_j)
        blocks = [(np.arange(m), self.i_e + np.arange(m)),  # e(k) in the tracking row k
                  (np.tile(self.low_k, self.n), c_low)]     # Σ_i P_i(k) in the tracking row k
        row0 = m
        blocks += [(row0 + eye, eye), (row0 + n_c + eye, eye)]  # c ≤ max, −c ≤ −min
        for sign_row in (row0 + 2 * n_c, row0 + 3 * n_c):        # ±(c(k) − c(k−1)) ≤ dc
            r, c = self._per_turbine(self.D_k, self.D_j)
            blocks.append((sign_row + r, c))
        if self.cap_MW is not None:                               # ĉ(k) ≤ P_rated / (κ_P U³)
            r, c = self._per_turbine(self.low_k, self.low_j)
            blocks.append((row0 + 4 * n_c + r, c))
        return blocks

    def _A_constant_values(self) -> list[np.ndarray]:
        n_c = self.n_c
        parts = [np.ones(n_c), -np.ones(n_c), np.tile(self.D_val, self.n),
                 -np.tile(self.D_val, self.n)]
        if self.cap_MW is not None:
            parts.append(np.tile(self.L1_low, self.n))
        return parts

    # ---- values of one step -----------------------------------------------------------------
    def P_values(self, step: ScaledStep) -> np.ndarray:
        """Values of P in pattern (COO) order."""
        gf2 = step.thrust_gain_MN**2
        parts = [(self.H_rate[None, :] + gf2[:, None] * self.H_load[None, :]).ravel(),
                 np.full(self.m, 2 * self.w.q)]
        if self.use_mean:
            parts += [(-2 * self.w.w_equalise * step.thrust_gain_MN[:, None]
                       * self.L1_low[None, :]).ravel(),
                      np.full(self.m, 2 * self.w.w_equalise * self.n)]
        return np.concatenate(parts)

    def A_values(self, step: ScaledStep) -> np.ndarray:
        """Values of A in pattern (COO) order."""
        tracking = (step.power_gain_MW[:, None] * self.L1_low[None, :]).ravel()
        return np.concatenate([np.ones(self.m), tracking, *self._A_const])

    def q_vector(self, step: ScaledStep) -> np.ndarray:
        gf, c0 = step.thrust_gain_MN, step.ct_filtered
        q_c = (gf**2 * c0)[:, None] * self.q_load[None, :]
        q_c[:, 0] -= 2 * self.w.r * step.ct_prev
        parts = [q_c.ravel(), np.zeros(self.m)]
        if self.use_mean:
            parts.append(-2 * self.w.w_equalise * np.sum(gf * c0) * self.a1)
        return np.concatenate(parts)

    def b_vector(self, step: ScaledStep) -> np.ndarray:
        p = self.params
        c0, n_c = step.ct_filtered, self.n_c
        free = c0[:, None] * self.a1[None, :]  # ĉ free response, (N, M), k = 1..M
        rate = np.full((self.n, self.m), p.dct_max)
        rate_up, rate_down = rate.copy(), rate.copy()
        rate_up[:, 0] += step.ct_prev
        rate_down[:, 0] -= step.ct_prev
        parts = [step.p_ref_MW - step.power_gain_MW @ free, np.full(n_c, p.ct_max),
                 np.full(n_c, -p.ct_min), rate_up.ravel(), rate_down.ravel()]
        if self.cap_MW is not None:
            # ĉ(k) never exceeds max(ct_max, ĉ(0)), so a larger bound is inactive; clipping
            # keeps the slack O(1) for turbines with U ≈ 0 instead of dividing by zero.
            inactive = 2.0 * max(p.ct_max, float(np.max(c0, initial=0.0))) + 1.0
            cap = rated_ct_bound(p, step.power_gain_MW * UNIT_W, c0, step.ct_prev)
            assert cap is not None  # params carry the cap
            bound = np.minimum(cap, inactive)
            parts.append((bound - free).ravel())
        return np.concatenate(parts)

    def constant(self, step: ScaledStep) -> float:
        gf2c02 = step.thrust_gain_MN**2 * step.ct_filtered**2
        return float(self.w.r * step.ct_prev @ step.ct_prev + gf2c02.sum() * self.const_load)

    def conic_data(self, step: ScaledStep) -> ConicData:
        return ConicData(P=self.P_pattern.matrix(self.P_values(step)), q=self.q_vector(step),
                         A=self.A_pattern.matrix(self.A_values(step)), b=self.b_vector(step),
                         n_zero=self.n_zero, n_nonneg=self.n_nonneg, constant=self.constant(step))
