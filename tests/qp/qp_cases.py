"""Random farm-QP instances and an independent reference formulation for the solver tests.

The reference is written the naive way on purpose: explicit filter-state variables ĉ with the
recursion as equality constraints, the mean thrust inline, its own unit scaling, solved by
Clarabel (through cvxpy) with tight tolerances and its default equilibration/refinement.
It shares no code with the solvers under test except the data classes.
"""

from __future__ import annotations

import itertools
import math

import cvxpy as cp
import numpy as np

from wfdmpc.qp.instance import QPParameters, QPStepData

TIGHT = {"tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-12, "tol_ktratio": 1e-10,
         "max_iter": 400, "verbose": False}


def random_instance(rng: np.random.Generator, n: int, m: int, *, cap: bool, s: float, w: float,
                    ) -> tuple[QPParameters, QPStepData]:
    """A feasible instance: rotor speeds 5–10 m/s, ĉ(0) ∈ [0.5, 2], references near the power."""
    U = rng.uniform(5.0, 10.0, n)
    ct_filtered = rng.uniform(0.5, 2.0, n)
    ct_prev = np.clip(ct_filtered + rng.uniform(-0.15, 0.15, n), 0.1, 2.0)
    base = QPParameters(horizon=m)
    power_now_W = base.kappa_P * U**3 * ct_filtered
    p_rated = None
    if cap:
        # Above every turbine's present power and last command: holding or lowering c is feasible.
        p_rated = float(rng.uniform(1.0, 1.3) * np.max(base.kappa_P * U**3
                                                      * np.maximum(ct_filtered, ct_prev)))
    params = QPParameters(horizon=m, p_rated_W=p_rated, s=s, w=w)
    ramp = 1.0 + rng.uniform(-0.2, 0.2) * np.arange(1, m + 1) / m
    p_ref_W = rng.uniform(0.8, 1.2) * power_now_W.sum() * ramp
    return params, QPStepData(U_mps=U, ct_filtered=ct_filtered, ct_prev=ct_prev, p_ref_W=p_ref_W)


def instance_grid(seed: int = 1) -> list[tuple[str, QPParameters, QPStepData]]:
    """≥ 20 instances: N ∈ {1,3,9,64}, M ∈ {1,5,10}, cap on/off, s ∈ {0,.5,1}, w ∈ {0,1e3}."""
    rng = np.random.default_rng(seed)
    out = []
    combos = list(itertools.product((1, 3, 9), (1, 5, 10), (False, True)))
    for i, (n, m, cap) in enumerate(combos):  # 18 small instances, s and w cycled
        s = (0.0, 0.5, 1.0)[i % 3]
        w = (0.0, 1e3)[(i // 3) % 2]
        out.append((f"N{n}-M{m}-cap{int(cap)}-s{s}-w{w:g}", *random_instance(
            rng, n, m, cap=cap, s=s, w=w)))
    for cap, s, w in ((False, 0.5, 1e3), (True, 0.0, 1e3), (False, 1.0, 0.0), (True, 0.5, 0.0)):
        out.append((f"N64-M10-cap{int(cap)}-s{s}-w{w:g}", *random_instance(
            rng, 64, 10, cap=cap, s=s, w=w)))
    return out


def reference_solve(params: QPParameters, data: QPStepData) -> np.ndarray:
    """Commands (N, M) of the naive explicit-state formulation, solved tightly."""
    n, m = data.turbines, params.horizon
    a = math.exp(-params.h_s / params.tau_s) if params.tau_s > 0 else 0.0
    area = math.pi * params.diameter_m**2 / 4
    kp = params.powerscale * 0.5 * params.rho_air_kgm3 * area * data.U_mps**3 / 1e6  # MW per C'_T
    kf = 0.5 * params.rho_air_kgm3 * area * data.U_mps**2 / 1e6  # MN per C'_T
    c = cp.Variable((n, m))
    x = cp.Variable((n, m + 1))  # ĉ(k), k = 0..M
    cons = [x[:, 0] == data.ct_filtered]
    cons += [x[:, k + 1] == a * x[:, k] + (1 - a) * c[:, k] for k in range(m)]
    cons += [c >= params.ct_min, c <= params.ct_max]
    cost = 0
    prev = data.ct_prev
    for k in range(m):
        cons.append(cp.abs(c[:, k] - prev) <= params.dct_max)
        cost += params.r / 1e12 * cp.sum_squares(c[:, k] - prev)
        prev = c[:, k]
    for k in range(1, m + 1):
        power = cp.multiply(kp, x[:, k])
        thrust = cp.multiply(kf, x[:, k])
        cost += params.q * cp.square(data.p_ref_W[k - 1] / 1e6 - cp.sum(power))
        cost += params.w * params.s * cp.sum_squares(thrust - cp.multiply(kf, x[:, k - 1]))
        cost += params.w * (1 - params.s) * 1e-2 * cp.sum_squares(thrust - cp.sum(thrust) / n)
        if params.p_rated_W is not None:
            cons.append(power <= params.p_rated_W / 1e6)
    problem = cp.Problem(cp.Minimize(cost), cons)
    problem.solve(solver=cp.CLARABEL, **TIGHT)
    assert problem.status == "optimal", problem.status
    return np.asarray(c.value)
