"""ADMM against an independent centralized cvxpy solve (tests/admm/admm_reference.py)."""

from __future__ import annotations

import numpy as np
import pytest
from admm_reference import objective_reference, reference_solve

from wfdmpc.admm.inprocess import InProcessADMM
from wfdmpc.admm.sequence import ClosedLoopSequence
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus

# deterministic: no wall-time cap can cut a test short on a loaded machine
SETTINGS = AdmmSettings(eps_rel=1e-6, max_wall_s=120.0)


def random_instance(p: QPParameters, N: int, seed: int) -> QPStepData:
    rng = np.random.default_rng(seed)
    U = rng.uniform(6.0, 11.0, N)
    alpha = p.kappa_P * U**3
    ct0 = rng.uniform(0.3, 1.5, N)
    if p.p_rated_W is not None:
        ct0 = np.minimum(ct0, 0.9 * p.p_rated_W / alpha)
    ct_prev = np.clip(ct0 + rng.uniform(-0.1, 0.1, N), p.ct_min, p.ct_max)
    base = float(np.sum(alpha * ct0))
    p_ref = base * (1.0 + 0.05 * np.sin(np.arange(1, p.horizon + 1) / 3.0)) * rng.uniform(0.9, 1.05)
    return QPStepData(U_mps=U, ct_filtered=ct0, ct_prev=ct_prev, p_ref_W=p_ref)


def violations(p: QPParameters, d: QPStepData, ct: np.ndarray) -> float:
    a = p.lag_a
    full = np.concatenate([d.ct_prev[:, None], ct], axis=1)
    worst = max(np.max(p.ct_min - ct), np.max(ct - p.ct_max),
                np.max(np.abs(np.diff(full, axis=1)) - p.dct_max))
    if p.p_rated_W is not None:
        chat = d.ct_filtered.copy()
        for k in range(p.horizon):
            chat = a * chat + (1 - a) * ct[:, k]
            worst = max(worst, np.max(p.kappa_P * d.U_mps**3 * chat - p.p_rated_W) / 1e6)
    return float(max(worst, 0.0))


@pytest.mark.parametrize("N", [3, 9])
@pytest.mark.parametrize("w", [0.0, 1e3])
@pytest.mark.parametrize("s", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("rated", [None, 5e6])
@pytest.mark.parametrize("backend", ["daqp", "clarabel"])
def test_matches_centralized_random(N: int, w: float, s: float, rated: float | None,
                                    backend: str) -> None:
    p = QPParameters(w=w, s=s, p_rated_W=rated)
    d = random_instance(p, N, seed=N * 100 + int(w) + int(10 * s) + (7 if rated else 0))
    c_ref, J_ref = reference_solve(p, d)
    settings = AdmmSettings(eps_rel=1e-6, max_wall_s=120.0, local_solver=backend)
    sol = InProcessADMM(p, N, settings).solve(d)
    assert sol.status is SolveStatus.OPTIMAL
    assert violations(p, d, sol.ct) <= 1e-7
    J = objective_reference(p, d, sol.ct)
    assert sol.objective == pytest.approx(J, rel=1e-9)  # reported J is the true J of ct
    assert (J - J_ref) / J_ref <= 1e-5
    assert J >= J_ref * (1 - 1e-7)  # the reference is optimal
    assert np.max(np.abs(sol.ct - c_ref)) <= 1e-3


def test_warm_sequence_N64_target() -> None:
    """N = 64, M = 10, w = 1e3, s = 0.5: warm steps need fewer iterations than a cold one, the
    median stays ≤ 30 and every step matches the centralized optimum."""
    p = QPParameters(w=1e3, s=0.5)
    seq = ClosedLoopSequence(p, 64, seed=3)
    solver = InProcessADMM(p, 64, AdmmSettings(max_wall_s=120.0))
    d = seq.data()
    iterations = []
    for _ in range(5):
        sol = solver.solve(d)
        c_ref, J_ref = reference_solve(p, d)
        assert sol.status is SolveStatus.OPTIMAL
        assert np.max(np.abs(sol.ct - c_ref)) <= 1e-3
        assert (objective_reference(p, d, sol.ct) - J_ref) / J_ref <= 1e-4
        iterations.append(sol.iterations)
        d = seq.advance(sol.ct)
    assert np.median(iterations[1:]) <= 30
    assert max(iterations[1:]) < iterations[0]


def test_live_subset_solves_the_subfarm() -> None:
    p = QPParameters(w=1e3, s=0.5)
    d = random_instance(p, 9, seed=5)
    live = {0, 1, 3, 4, 6, 7, 8}
    idx = sorted(live)
    sub = QPStepData(U_mps=d.U_mps[idx], ct_filtered=d.ct_filtered[idx], ct_prev=d.ct_prev[idx],
                     p_ref_W=d.p_ref_W * 7 / 9)
    d_scaled = QPStepData(U_mps=d.U_mps, ct_filtered=d.ct_filtered, ct_prev=d.ct_prev,
                          p_ref_W=sub.p_ref_W)
    c_ref, J_ref = reference_solve(p, sub)
    sol = InProcessADMM(p, 9, SETTINGS).solve(d_scaled, live=live)
    assert sol.status is SolveStatus.OPTIMAL
    assert np.all(np.isnan(sol.ct[[2, 5]]))
    assert np.max(np.abs(sol.ct[idx] - c_ref)) <= 1e-3
    assert sol.objective == pytest.approx(objective_reference(p, sub, sol.ct[idx]), rel=1e-9)
    assert (sol.objective - J_ref) / J_ref <= 1e-5


def test_infeasible_local_constraints_reported() -> None:
    p = QPParameters()
    d = random_instance(p, 3, seed=1)
    bad = QPStepData(U_mps=d.U_mps, ct_filtered=d.ct_filtered,
                     ct_prev=np.array([3.0, 1.0, 1.0]), p_ref_W=d.p_ref_W)  # 1.0 above ct_max
    sol = InProcessADMM(p, 3, SETTINGS).solve(bad)
    assert sol.status is SolveStatus.INFEASIBLE
    assert not sol.status.usable


def test_registered_as_admm_method() -> None:
    from wfdmpc.qp.registry import make_solver

    p = QPParameters(w=1e3, s=0.5)
    d = random_instance(p, 4, seed=9)
    solver = make_solver("admm", p, 4)
    assert isinstance(solver, InProcessADMM)
    sol = solver.solve(d)
    c_ref, _ = reference_solve(p, d)
    assert sol.status is SolveStatus.OPTIMAL and np.max(np.abs(sol.ct - c_ref)) <= 1e-3


def test_a_turbine_estimated_at_zero_wind_is_solved_with_the_others() -> None:
    """U = 0 (the schema's lower end; deep in a 16 × 16 farm an estimate may reach it): the
    turbine makes no power (α = 0, price gain 0), and ADMM still finds the centralized optimum
    (the 256-agent benchmark crashed here with a division by zero)."""
    p = QPParameters(w=1e3, s=0.5)
    d = random_instance(p, 9, seed=11)
    U = d.U_mps.copy()
    U[4] = 0.0
    d0 = QPStepData(U_mps=U, ct_filtered=d.ct_filtered, ct_prev=d.ct_prev, p_ref_W=d.p_ref_W)
    c_ref, J_ref = reference_solve(p, d0)
    sol = InProcessADMM(p, 9, SETTINGS).solve(d0)
    assert sol.status is SolveStatus.OPTIMAL
    assert np.max(np.abs(sol.ct - c_ref)) <= 1e-3
    assert (objective_reference(p, d0, sol.ct) - J_ref) / J_ref <= 1e-5
