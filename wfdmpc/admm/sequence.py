"""A closed-loop-like sequence of farm-QP steps for testing and benchmarking ADMM (pure).

Wind speeds follow a wake-like profile (rows along the flow get slower) with slow per-turbine
oscillations; P_ref(k) is a slowly varying fraction of the available (greedy, rated-capped)
power. After each step the caller feeds back the applied solution: ĉ(1) becomes ĉ(0) and c(0)
becomes c(−1), as in the closed loop.
"""

from __future__ import annotations

import math

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData


class ClosedLoopSequence:
    """Generator of ``QPStepData`` for ``n_turbines`` turbines, one step of h per ``advance``.

    U_inf_mps: free-stream speed (m/s, > 0); reference_fraction: P_ref / P_avail in (0, 1];
    U_swing, ref_swing: relative amplitudes of the slow variations (≥ 0); seed: RNG seed.
    """

    def __init__(self, params: QPParameters, n_turbines: int, *, U_inf_mps: float = 9.0,
                 reference_fraction: float = 0.8, U_swing: float = 0.01,
                 ref_swing: float = 0.05, seed: int = 0) -> None:
        if n_turbines < 1:
            raise ValueError(f"n_turbines = {n_turbines} is out of range (allowed: ≥ 1)")
        if not U_inf_mps > 0:
            raise ValueError(f"U_inf_mps = {U_inf_mps} is out of range (allowed: > 0 m/s)")
        if not 0 < reference_fraction <= 1:
            raise ValueError(f"reference_fraction = {reference_fraction} is out of range "
                             "(allowed: (0, 1])")
        if U_swing < 0 or ref_swing < 0:
            raise ValueError("U_swing and ref_swing must be ≥ 0")
        self.params, self.N = params, n_turbines
        self.fraction, self.U_swing, self.ref_swing = reference_fraction, U_swing, ref_swing
        rng = np.random.default_rng(seed)
        per_row = max(1, math.ceil(math.sqrt(n_turbines)))
        row = np.arange(n_turbines) % per_row  # position along the flow
        deficit = np.where(row == 0, 0.0, 0.22 + 0.03 * np.log1p(row))
        self.U0_mps = U_inf_mps * (1.0 - deficit) * (1.0 + 0.03 * rng.standard_normal(n_turbines))
        self.phase = rng.uniform(0, 2 * math.pi, n_turbines)
        self.t = 0
        U = self.U_at(0)
        alpha = params.kappa_P * U**3
        ct0 = np.clip(self.p_ref_at(0) / alpha.sum(), params.ct_min, params.ct_max)
        if params.p_rated_W is not None:
            ct0 = np.minimum(ct0, 0.95 * params.p_rated_W / alpha)
        self.ct_filtered = np.full(n_turbines, 1.0) * ct0
        self.ct_prev = self.ct_filtered.copy()

    def U_at(self, t: float) -> np.ndarray:
        """Rotor-disk speeds (m/s), shape (N,), at time t (steps)."""
        return self.U0_mps * (1.0 + self.U_swing * np.sin(2 * math.pi * t / 120.0 + self.phase))

    def available_W(self, t: float) -> float:
        """Greedy farm power at C'_T,max, each turbine capped at rated power (W)."""
        p = self.params
        P = p.kappa_P * self.U_at(t) ** 3 * p.ct_max
        if p.p_rated_W is not None:
            P = np.minimum(P, p.p_rated_W)
        return float(P.sum())

    def p_ref_at(self, t: float) -> float:
        """The farm reference at time t (W)."""
        wiggle = 1.0 + self.ref_swing * math.sin(2 * math.pi * t / 60.0)
        return self.fraction * self.available_W(t) * wiggle

    def data(self) -> QPStepData:
        """This step's QP data (U held over the horizon, P_ref(k) for k = 1..M)."""
        M = self.params.horizon
        p_ref = np.array([self.p_ref_at(self.t + k) for k in range(1, M + 1)])
        return QPStepData(U_mps=self.U_at(self.t), ct_filtered=self.ct_filtered.copy(),
                          ct_prev=self.ct_prev.copy(), p_ref_W=p_ref)

    def advance(self, ct: np.ndarray) -> QPStepData:
        """Apply commands ``ct`` (N, M): ĉ(1) → ĉ(0), c(0) → c(−1); return the next step's data."""
        ct = np.asarray(ct, dtype=float)
        if ct.shape != (self.N, self.params.horizon):
            raise ValueError(f"ct has shape {ct.shape}, expected {(self.N, self.params.horizon)}")
        a = self.params.lag_a
        self.ct_filtered = a * self.ct_filtered + (1.0 - a) * ct[:, 0]
        self.ct_prev = ct[:, 0].copy()
        self.t += 1
        return self.data()
