"""Both farm-QP solvers against an independent formulation, KKT-style checks, special cases."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from qp_cases import instance_grid, reference_solve

from wfdmpc.qp.clarabel_qp import ClarabelFarmQP
from wfdmpc.qp.cvxpy_qp import CvxpyFarmQP
from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus
from wfdmpc.qp.prediction import constraint_violations, objective_SI, objective_terms_SI, predict
from wfdmpc.qp.registry import make_solver

SOLVERS = {"cvxpy": CvxpyFarmQP, "clarabel": ClarabelFarmQP}
GRID = instance_grid()
CT_TOL = 1e-5 * (QPParameters().ct_max - QPParameters().ct_min)  # ~1e-5 of the C'_T range
FEAS_TOL = 1e-7


@functools.cache
def _reference(index: int) -> np.ndarray:
    _, params, data = GRID[index]
    return reference_solve(params, data)


def _assert_feasible(params: QPParameters, data: QPStepData, ct: np.ndarray) -> None:
    v = constraint_violations(params, data, ct)
    assert v["ct_min"] <= FEAS_TOL and v["ct_max"] <= FEAS_TOL and v["rate"] <= FEAS_TOL, v
    # the cap is checked in W; 1e-7 of the rated power
    if params.p_rated_W is not None:
        assert v["rated_power_W"] <= FEAS_TOL * params.p_rated_W, v


def test_grid_covers_the_required_cases() -> None:
    assert len(GRID) >= 20
    sizes = {d.turbines for _, _, d in GRID}
    assert sizes == {1, 3, 9, 64}
    assert {p.horizon for _, p, _ in GRID} == {1, 5, 10}
    assert {p.s for _, p, _ in GRID} == {0.0, 0.5, 1.0}
    assert {p.w for _, p, _ in GRID} == {0.0, 1e3}
    assert {p.p_rated_W is None for _, p, _ in GRID} == {True, False}


@pytest.mark.parametrize("method", list(SOLVERS))
@pytest.mark.parametrize("index", range(len(GRID)), ids=[name for name, _, _ in GRID])
def test_solver_matches_independent_formulation(method: str, index: int) -> None:
    _, params, data = GRID[index]
    ref = _reference(index)
    sol = SOLVERS[method](params, data.turbines).solve(data)
    assert sol.status is SolveStatus.OPTIMAL
    assert sol.ct.shape == (data.turbines, params.horizon)
    np.testing.assert_allclose(sol.ct, ref, rtol=0, atol=CT_TOL)
    j_ref = objective_SI(params, data, ref)
    assert sol.objective == pytest.approx(j_ref, rel=1e-7)
    # (c) the solver's own optimal value (plus its constant terms) is the SI cost of its answer
    assert sol.info["objective_solver_SI"] == pytest.approx(sol.objective, rel=1e-9)
    _assert_feasible(params, data, sol.ct)


def _quadratic_minimiser(params: QPParameters, data: QPStepData) -> np.ndarray:
    """argmin J without constraints, from objective_SI alone (J is exactly quadratic in c)."""
    n, m = data.turbines, params.horizon
    size = n * m

    def J(x: np.ndarray) -> float:
        return objective_SI(params, data, x.reshape(n, m))

    x0 = np.repeat(data.ct_filtered, m)  # expand around a typical point to limit cancellation
    j0, eye = J(x0), np.eye(size)
    single = np.array([J(x0 + eye[i]) for i in range(size)])
    minus = np.array([J(x0 - eye[i]) for i in range(size)])
    H = np.empty((size, size))
    for i in range(size):
        for j in range(i, size):
            H[i, j] = H[j, i] = (J(x0 + eye[i] + eye[j]) - single[i] - single[j] + j0
                                 if i != j else single[i] - 2 * j0 + minus[i])
    grad = (single - minus) / 2
    return (x0 - np.linalg.solve(H, grad)).reshape(n, m)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_interior_optimum_equals_the_stationary_point(method: str) -> None:
    """No solver in the loop: where no constraint binds, the QP optimum solves ∇J = 0."""
    params = QPParameters(horizon=4, w=1e3, s=0.5, dct_max=0.5)
    data = QPStepData(U_mps=np.array([8.5, 7.0, 6.5]), ct_filtered=np.array([1.2, 1.5, 1.6]),
                      ct_prev=np.array([1.25, 1.45, 1.6]),
                      p_ref_W=np.full(4, 1.03 * predict(params, QPStepData(
                          U_mps=np.array([8.5, 7.0, 6.5]), ct_filtered=np.array([1.2, 1.5, 1.6]),
                          ct_prev=np.zeros(3), p_ref_W=np.zeros(4)), np.zeros((3, 4)))
                          .farm_power_W[0]))
    c_star = _quadratic_minimiser(params, data)
    v = constraint_violations(params, data, c_star)
    margin = min(np.min(c_star - params.ct_min), np.min(params.ct_max - c_star))
    assert max(v.values()) == 0 and margin > 0.05  # the stationary point is strictly interior
    sol = SOLVERS[method](params, 3).solve(data)
    np.testing.assert_allclose(sol.ct, c_star, atol=1e-6)


def _far_above(n: int, m: int, **kw: float) -> tuple[QPParameters, QPStepData]:
    params = QPParameters(horizon=m, **kw)
    U = np.linspace(6.0, 9.0, n)
    greedy_W = np.sum(params.kappa_P * U**3 * params.ct_max)
    data = QPStepData(U_mps=U, ct_filtered=np.linspace(0.8, 1.2, n),
                      ct_prev=np.linspace(0.85, 1.25, n), p_ref_W=np.full(m, 10 * greedy_W))
    return params, data


@pytest.mark.parametrize("method", list(SOLVERS))
@pytest.mark.parametrize("w", [0.0, 1e3])
def test_reference_far_above_available_saturates_rate_then_ct_max(method: str, w: float) -> None:
    params, data = _far_above(5, 10, w=w, s=0.5)
    sol = SOLVERS[method](params, 5).solve(data)
    assert sol.status is SolveStatus.OPTIMAL
    # tracking dominates: ramp at the rate limit from c(−1) until C'_T,max, then stay there
    k = np.arange(10)
    expected = np.minimum(params.ct_max, data.ct_prev[:, None] + (k + 1) * params.dct_max)
    np.testing.assert_allclose(sol.ct, expected, atol=FEAS_TOL)
    assert np.all(sol.ct[:, -1] >= params.ct_max - FEAS_TOL)
    _assert_feasible(params, data, sol.ct)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_small_dct_max_makes_the_rate_constraint_bind(method: str) -> None:
    params = QPParameters(horizon=5, dct_max=0.01)
    U = np.array([7.0, 8.0, 9.0])
    ct = np.array([1.0, 1.2, 1.4])
    now_W = np.sum(params.kappa_P * U**3 * ct)
    data = QPStepData(U_mps=U, ct_filtered=ct, ct_prev=ct, p_ref_W=np.full(5, 1.2 * now_W))
    sol = SOLVERS[method](params, 3).solve(data)
    dct = np.diff(np.concatenate([data.ct_prev[:, None], sol.ct], axis=1), axis=1)
    np.testing.assert_allclose(dct[:, 0], params.dct_max, atol=FEAS_TOL)
    assert np.max(np.abs(dct)) <= params.dct_max + FEAS_TOL


@pytest.mark.parametrize("method", list(SOLVERS))
def test_rated_cap_binds_and_holds(method: str) -> None:
    base, data = _far_above(4, 10)
    # the strongest turbine may reach only ĉ = 1.6 before hitting the cap
    p_rated = float(base.kappa_P * data.U_mps.max() ** 3 * 1.6)
    params = QPParameters(horizon=10, p_rated_W=p_rated)
    sol = SOLVERS[method](params, 4).solve(data)
    power_W = predict(params, data, sol.ct).power_W[:, 1:]
    assert power_W.max() <= p_rated * (1 + 1e-7)
    assert power_W[-1, -1] == pytest.approx(p_rated, rel=1e-6)  # the strongest turbine, k = M
    _assert_feasible(params, data, sol.ct)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_w0_tracking_is_met_and_r_breaks_the_tie(method: str) -> None:
    """w = 0: only the rate term chooses among the splits of the same farm power."""
    U = np.array([9.0, 7.2, 6.8, 6.5])
    ct = np.array([1.0, 1.1, 1.2, 1.3])
    params = QPParameters(horizon=10, w=0.0)
    now_W = np.sum(params.kappa_P * U**3 * ct)
    step = 0.02  # small enough that no rate or box constraint binds
    data = QPStepData(U_mps=U, ct_filtered=ct, ct_prev=ct, p_ref_W=np.full(10, (1 + step) * now_W))
    sol = SOLVERS[method](params, 4).solve(data)
    farm_W = predict(params, data, sol.ct).farm_power_W
    # the lag delays it; by the end of the horizon ≥ 90 % of the step is delivered
    assert farm_W[-1] - now_W >= 0.9 * step * now_W
    assert abs(farm_W[-1] - data.p_ref_W[-1]) <= 0.1 * step * now_W
    dct = np.diff(np.concatenate([ct[:, None], sol.ct], axis=1), axis=1)
    assert np.max(np.abs(dct)) < params.dct_max - 0.01
    # Only Σ P_i matters to q, so the r term picks the split with minimal Σ Δc²: with no
    # constraint binding, each turbine's whole trajectory change is ∝ its power gain U³.
    change = (sol.ct - ct[:, None]) / (U**3)[:, None]
    np.testing.assert_allclose(change, np.repeat(change[:1], 4, axis=0), rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(sol.ct, reference_solve(params, data), atol=CT_TOL)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_load_weights_act_on_their_terms(method: str) -> None:
    """Optimality: raising the weight of one term cannot increase that term at the optimum."""
    _, p0, data = GRID[[name for name, _, _ in GRID].index("N9-M10-cap0-s0.5-w1000")]
    terms = {}
    for s, w in ((0.0, 0.0), (0.0, 1e3), (1.0, 0.0), (1.0, 1e3)):
        params = QPParameters(horizon=p0.horizon, s=s, w=w)
        ct = SOLVERS[method](params, data.turbines).solve(data).ct
        terms[s, w] = objective_terms_SI(QPParameters(horizon=p0.horizon, s=s, w=1.0), data, ct)
    assert terms[0.0, 1e3]["equalise"] < terms[0.0, 0.0]["equalise"]  # s = 0: spread only
    assert terms[1.0, 1e3]["dynamic"] < terms[1.0, 0.0]["dynamic"]  # s = 1: baseline, ΔF only


@pytest.mark.parametrize("method", list(SOLVERS))
def test_infeasible_instance_reports_infeasible(method: str) -> None:
    params = QPParameters(horizon=3)
    # c(−1) = 2.5 with dC'_T = 0.2 cannot reach C'_T,max = 2 at k = 0
    data = QPStepData(U_mps=np.array([8.0, 8.0]), ct_filtered=np.ones(2),
                      ct_prev=np.array([1.0, 2.5]), p_ref_W=np.full(3, 5e6))
    sol = SOLVERS[method](params, 2).solve(data)
    assert sol.status is SolveStatus.INFEASIBLE and not sol.status.usable
    assert np.all(np.isnan(sol.ct))


@pytest.mark.parametrize("method", list(SOLVERS))
def test_data_not_matching_the_solver_is_refused(method: str) -> None:
    solver = SOLVERS[method](QPParameters(horizon=3), 2)
    good = dict(U_mps=np.ones(2) * 8, ct_filtered=np.ones(2), ct_prev=np.ones(2))
    with pytest.raises(ValueError, match="built for 2"):
        solver.solve(QPStepData(U_mps=np.ones(3) * 8, ct_filtered=np.ones(3), ct_prev=np.ones(3),
                                p_ref_W=np.ones(3)))
    with pytest.raises(ValueError, match="p_ref_W has 4 entries"):
        solver.solve(QPStepData(**good, p_ref_W=np.ones(4)))
    with pytest.raises(ValueError, match="n_turbines"):
        SOLVERS[method](QPParameters(), 0)


def test_repeated_solves_update_in_place_and_match_rebuilds() -> None:
    """The update path (same pattern, new values) gives the answer of a freshly built solver."""
    updated = make_solver("centralized", GRID[-4][1], 64)
    for index in (len(GRID) - 4, len(GRID) - 4):
        _, params, data = GRID[index]
        rng = np.random.default_rng(index)
        for _ in range(3):
            step = QPStepData(U_mps=data.U_mps * rng.uniform(0.95, 1.05, 64),
                              ct_filtered=data.ct_filtered, ct_prev=data.ct_prev,
                              p_ref_W=data.p_ref_W * rng.uniform(0.9, 1.1))
            a = updated.solve(step)
            b = ClarabelFarmQP(params, 64, rebuild=True).solve(step)
            np.testing.assert_allclose(a.ct, b.ct, atol=CT_TOL)
    assert updated._solver.is_data_update_allowed()


def test_cvxpy_problem_is_dpp_and_compiled_once() -> None:
    _, params, data = GRID[10]
    solver = CvxpyFarmQP(params, data.turbines)
    assert solver.problem.is_dpp()
    solver.solve(data)
    cache = solver.problem._cache.param_prog
    solver.solve(QPStepData(U_mps=data.U_mps * 1.02, ct_filtered=data.ct_filtered,
                            ct_prev=data.ct_prev, p_ref_W=data.p_ref_W))
    assert solver.problem._cache.param_prog is cache  # parameters updated, not recompiled
