"""The farm QP's prediction model and SI cost (docs/design.md §4, paper eqs. 6–9), pure numpy.

This module is the single reference for what the QP means. Solvers assemble the same model in
their own form; the objective they report is recomputed here so that every method's J is the
same function of the commands.

Shapes: N turbines, horizon M. Commands ``ct`` have shape (N, M) for k = 0..M−1; predicted
quantities have shape (N, M+1) for k = 0..M (column 0 is the present, fixed by the data).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData


def lag_matrices(params: QPParameters) -> tuple[np.ndarray, np.ndarray]:
    """The first-order C'_T lag in closed form: ĉ(k) = a^k ĉ(0) + Σ_j L[k, j] c(j).

    Returns ``a_pow`` of shape (M+1,) with a^k, and ``L`` of shape (M+1, M) with
    L[k, j] = (1 − a) a^(k−1−j) for j < k and 0 otherwise (row 0 is zero). Read-only arrays,
    built once per (a, M): every agent's step set-up needs them (the rated bound).
    """
    return _lag_matrices(params.lag_a, params.horizon)


@functools.lru_cache(maxsize=64)
def _lag_matrices(a: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(m + 1)
    a_pow = a**k
    lag = k[:, None] - 1 - np.arange(m)[None, :]  # k - 1 - j
    # 0 ** 0 = 1 handles tau = 0 (a = 0): the filter passes c(k-1) straight through.
    L = np.where(lag >= 0, (1.0 - a) * a ** np.maximum(lag, 0), 0.0)
    a_pow.flags.writeable = False
    L.flags.writeable = False
    return a_pow, L


def rated_ct_bound(params: QPParameters, power_gain_W: np.ndarray, ct_filtered: np.ndarray,
                   ct_prev: np.ndarray) -> np.ndarray | None:
    """Upper bound on ĉ_i(k), k = 1..M, from the rated cap P_i(k) ≤ P_rated; shape (N, M).

    The cap is P_rated/(κ_P U_i³) in C'_T terms. A gust can lift U faster than ĉ may fall (the
    lag and the rate limit bound how fast it falls), and then no command meets the cap at the
    first steps: there the bound is loosened to the lowest ĉ(k) the fastest allowed decrease
    reaches, so the QP stays feasible and the turbine sheds load as fast as it can. Where the cap
    can be met the bound is the cap itself. Every solver uses this one bound, so centralized and
    distributed answers stay the same point. None without a cap. ``power_gain_W`` = κ_P U_i³.
    """
    if params.p_rated_W is None:
        return None
    a_pow, L = lag_matrices(params)
    steps = np.arange(1, params.horizon + 1)
    fastest = np.clip(np.asarray(ct_prev, dtype=float)[:, None] - steps[None, :] * params.dct_max,
                      params.ct_min, params.ct_max)  # c(j), j = 0..M−1
    lowest = np.asarray(ct_filtered, dtype=float)[:, None] * a_pow[None, 1:] + fastest @ L[1:].T
    gain = np.asarray(power_gain_W, dtype=float)
    with np.errstate(divide="ignore"):
        cap = np.where(gain > 0, params.p_rated_W / np.where(gain > 0, gain, 1.0), np.inf)
    # a hair above the reachable minimum, so that solver tolerances never make it infeasible
    return np.maximum(cap[:, None], lowest + 1e-9 * (1.0 + np.abs(lowest)))


@dataclass(frozen=True)
class Prediction:
    """Predicted filtered C'_T, power (W) and thrust (N) for k = 0..M, each of shape (N, M+1)."""

    ct_filtered: np.ndarray
    power_W: np.ndarray
    thrust_N: np.ndarray

    @property
    def farm_power_W(self) -> np.ndarray:
        """Σ_i P_i(k), shape (M+1,)."""
        return self.power_W.sum(axis=0)

    @property
    def mean_thrust_N(self) -> np.ndarray:
        """F̄(k) = mean_i F_i(k), shape (M+1,)."""
        return self.thrust_N.mean(axis=0)


def _check_commands(params: QPParameters, data: QPStepData, ct: np.ndarray) -> np.ndarray:
    ct = np.asarray(ct, dtype=float)
    expected = (data.turbines, params.horizon)
    if ct.shape != expected:
        raise ValueError(f"ct has shape {ct.shape}, expected (N, M) = {expected}")
    if data.p_ref_W.size != params.horizon:
        raise ValueError(f"p_ref_W has {data.p_ref_W.size} entries, expected M = {params.horizon}")
    return ct


def predict(params: QPParameters, data: QPStepData, ct: np.ndarray) -> Prediction:
    """Run the prediction model (eqs. 6–8) for commands ``ct`` of shape (N, M)."""
    ct = _check_commands(params, data, ct)
    a_pow, L = lag_matrices(params)
    ct_hat = data.ct_filtered[:, None] * a_pow[None, :] + ct @ L.T
    power_W = params.kappa_P * (data.U_mps**3)[:, None] * ct_hat
    thrust_N = params.kappa_F * (data.U_mps**2)[:, None] * ct_hat
    return Prediction(ct_filtered=ct_hat, power_W=power_W, thrust_N=thrust_N)


def objective_terms_SI(params: QPParameters, data: QPStepData, ct: np.ndarray) -> dict[str, float]:
    """The cost J split into its weighted terms (SI: W², N², C'_T² times the weights).

    Keys: ``tracking`` (q Σ (P_ref − ΣP)²), ``dynamic`` (w s Σ ΔF²), ``equalise``
    (w (1−s) 1e-2 Σ (F − F̄)²), ``rate`` (r Σ Δc², including c(0) − c(−1)).
    """
    pred = predict(params, data, ct)
    ct = np.asarray(ct, dtype=float)
    tracking = data.p_ref_W - pred.farm_power_W[1:]
    dthrust = np.diff(pred.thrust_N, axis=1)
    spread = pred.thrust_N[:, 1:] - pred.mean_thrust_N[None, 1:]
    dct = np.diff(np.concatenate([data.ct_prev[:, None], ct], axis=1), axis=1)
    return {
        "tracking": params.q * float(np.sum(tracking**2)),
        "dynamic": params.w_dynamic * float(np.sum(dthrust**2)),
        "equalise": params.w_equalise * float(np.sum(spread**2)),
        "rate": params.r * float(np.sum(dct**2)),
    }


def objective_SI(params: QPParameters, data: QPStepData, ct: np.ndarray) -> float:
    """The cost J of docs/design.md §4 in SI units for commands ``ct`` of shape (N, M)."""
    return float(sum(objective_terms_SI(params, data, ct).values()))


def constraint_violations(
    params: QPParameters, data: QPStepData, ct: np.ndarray
) -> dict[str, float]:
    """Largest violation of each constraint kind (0 when satisfied).

    Keys: ``ct_min``, ``ct_max`` (C'_T units), ``rate`` (|c(k) − c(k−1)| − dC'_T, k = 0..M−1,
    with c(−1) from the data), ``rated_power_W`` (max_k≥1 P_i(k) − P_rated, W; 0 without a cap).
    """
    ct = _check_commands(params, data, ct)
    dct = np.diff(np.concatenate([data.ct_prev[:, None], ct], axis=1), axis=1)
    out = {
        "ct_min": float(np.max(params.ct_min - ct, initial=0.0)),
        "ct_max": float(np.max(ct - params.ct_max, initial=0.0)),
        "rate": float(np.max(np.abs(dct) - params.dct_max, initial=0.0)),
        "rated_power_W": 0.0,
    }
    if params.p_rated_W is not None:  # against the cap itself, not the loosened bound
        power_W = predict(params, data, ct).power_W[:, 1:]
        out["rated_power_W"] = float(np.max(power_W - params.p_rated_W, initial=0.0))
    return {k: max(v, 0.0) for k, v in out.items()}


def setpoints_W(params: QPParameters, data: QPStepData, ct: np.ndarray) -> np.ndarray:
    """Power setpoints sent to the turbines, P_i* = κ_P U_i³ ĉ_i(1) (paper eq. 12), shape (N,)."""
    return predict(params, data, ct).power_W[:, 1]
