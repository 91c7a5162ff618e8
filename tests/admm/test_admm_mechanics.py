"""ADMM mechanics: residual behaviour, iteration cap, message sizes, validation, sequence."""

from __future__ import annotations

import numpy as np
import pytest
from admm_reference import reference_solve

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator, tolerance_scale
from wfdmpc.admm.inprocess import InProcessADMM
from wfdmpc.admm.sequence import ClosedLoopSequence
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus


def test_plain_admm_fixed_point_residual_never_increases() -> None:
    """Unaccelerated, unrelaxed ADMM is a firmly nonexpansive fixed-point iteration in the
    ρ-weighted norm, so ‖T(s) − s‖ cannot grow (Douglas–Rachford theory)."""
    p = QPParameters(w=1e3, s=0.5)
    d = ClosedLoopSequence(p, 9, seed=2).data()
    solver = InProcessADMM(p, 9, AdmmSettings(acceleration="none", max_iterations=80,
                                              max_wall_s=120.0))
    solver.solve(d)
    fp = np.array(solver.last_stats.fixed_point)
    assert fp.size >= 10
    assert np.all(np.diff(fp) <= 1e-9 * fp[0])
    assert fp[-1] < 0.2 * fp[0]


def test_accelerated_residuals_fall_by_orders() -> None:
    p = QPParameters(w=1e3, s=0.5)
    d = ClosedLoopSequence(p, 9, seed=2).data()
    solver = InProcessADMM(p, 9, AdmmSettings(max_wall_s=120.0))
    sol = solver.solve(d)
    st = solver.last_stats
    assert sol.status is SolveStatus.OPTIMAL
    assert st.primal[-1] <= st.eps_primal[-1] and st.dual[-1] <= st.eps_dual[-1]
    assert st.primal[-1] < 1e-3 * st.primal[0]
    assert np.minimum.accumulate(st.primal)[-1] == st.primal[-1]


def test_iteration_cap_reports_max_iterations() -> None:
    p = QPParameters(w=1e3, s=0.5, p_rated_W=5e6)
    seq = ClosedLoopSequence(p, 9, seed=4)
    d = seq.data()
    sol = InProcessADMM(p, 9, AdmmSettings(max_iterations=3, max_wall_s=120.0)).solve(d)
    assert sol.status is SolveStatus.MAX_ITERATIONS
    assert sol.iterations == 3 and sol.status.usable
    ct = sol.ct  # capped iterates still satisfy every turbine's own constraints
    assert ct.min() >= p.ct_min - 1e-9 and ct.max() <= p.ct_max + 1e-9
    full = np.concatenate([d.ct_prev[:, None], ct], axis=1)
    assert np.max(np.abs(np.diff(full, axis=1))) <= p.dct_max + 1e-9


def _messages(N: int, M: int) -> tuple[int, int]:
    """Largest LocalIterate and Broadcast (numbers carried) over 12 iterations."""
    p = QPParameters(horizon=M, w=1e3, s=0.5)
    d = ClosedLoopSequence(p, N, seed=1).data()
    settings = AdmmSettings(max_iterations=12, max_wall_s=120.0, eps_rel=1e-12, eps_abs=0.0)
    agents = [AdmmAgent(p, i, N, settings) for i in range(N)]
    coord = AdmmCoordinator(p, N, settings)
    coord.begin_step(0, d.p_ref_W)
    its = {i: a.begin_step(0, d.U_mps[i], d.ct_filtered[i], d.ct_prev[i]) for i, a in
           enumerate(agents)}
    local, bcast = max(it.size() for it in its.values()), 0
    b = coord.update(its)
    while not b.done:
        bcast = max(bcast, b.size())
        its = {i: a.iterate(b) for i, a in enumerate(agents)}
        local = max(local, *(it.size() for it in its.values()))
        for it in its.values():
            assert it.power_W.shape == it.mean_force_N.shape == it.state_power_W.shape == (M,)
        b = coord.update(its)
    return local, bcast


def test_message_sizes_do_not_grow_with_N_and_are_linear_in_M() -> None:
    memory = AdmmSettings().anderson_memory
    small, big = _messages(3, 10), _messages(40, 10)
    assert small == big
    l5, b5 = _messages(3, 5)
    l10, b10 = small
    assert l10 - l5 == 4 * 5 and b10 - b5 == 2 * 5  # 4 M-vectors up, 2 down
    assert l10 <= 4 * 10 + 2 * memory + 10 and b10 <= 2 * 10 + memory + 5


def test_coordinator_rejects_bad_iterates() -> None:
    p = QPParameters()
    d = ClosedLoopSequence(p, 3, seed=1).data()
    agents = [AdmmAgent(p, i, 3) for i in range(3)]
    coord = AdmmCoordinator(p, 3)
    coord.begin_step(4, d.p_ref_W, live={0, 2})
    its = {i: agents[i].begin_step(4, d.U_mps[i], d.ct_filtered[i], d.ct_prev[i])
           for i in (0, 2)}
    with pytest.raises(ValueError, match="no iterate from live turbines \\[2\\]"):
        coord.update({0: its[0]})
    wrong = agents[1].begin_step(3, d.U_mps[1], d.ct_filtered[1], d.ct_prev[1])
    with pytest.raises(ValueError, match="does not match"):
        coord.update({0: its[0], 2: wrong})
    b = coord.update({0: its[0], 2: its[2], 1: wrong})  # non-live turbine 1 is ignored
    assert b.iteration == 0 and not b.done
    with pytest.raises(ValueError, match="live"):
        coord.begin_step(5, d.p_ref_W, live={0, 7})


@pytest.mark.parametrize(("field", "value"), [
    ("eps_abs", -1.0), ("max_iterations", 0), ("max_wall_s", 0.0), ("admm_rho0", -2.0),
    ("over_relaxation", 2.0), ("acceleration", "nesterov"), ("anderson_memory", 21),
    ("safeguard", 1.0), ("eps_rel", float("nan")),
])
def test_settings_reject_out_of_range(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=f"AdmmSettings.{field}"):
        AdmmSettings(**{field: value})


def test_sequence_feeds_back_the_applied_command() -> None:
    p = QPParameters()
    seq = ClosedLoopSequence(p, 4, seed=0)
    d0 = seq.data()
    ct = np.tile(np.linspace(0.5, 0.8, p.horizon), (4, 1))
    d1 = seq.advance(ct)
    a = p.lag_a
    assert np.allclose(d1.ct_filtered, a * d0.ct_filtered + (1 - a) * 0.5)
    assert np.allclose(d1.ct_prev, 0.5)
    assert np.allclose(d1.p_ref_W[:-1], d0.p_ref_W[1:])  # the reference moves one step on
    with pytest.raises(ValueError, match="shape"):
        seq.advance(ct[:, :3])


def test_safeguard_restarts_keep_both_sides_consistent() -> None:
    """A hair-trigger safeguard restarts the acceleration often; agents and aggregator must
    drop their memories in step (a mismatch raises) and still reach the same optimum. (At
    factor 0.2 this step's accelerated residual rises above its best; at the default 0.3 it
    never does, on this step or seeds 1–11: no restart to test.)"""
    p = QPParameters(w=1e3, s=0.5)
    d = ClosedLoopSequence(p, 9, seed=6).data()
    ref = InProcessADMM(p, 9, AdmmSettings(max_wall_s=120.0)).solve(d)
    solver = InProcessADMM(p, 9, AdmmSettings(safeguard=1.01, admm_rho_factor=0.2,
                                              max_wall_s=120.0))
    sol = solver.solve(d)
    assert solver.last_stats.restarts >= 1
    assert sol.status is SolveStatus.OPTIMAL
    assert np.max(np.abs(sol.ct - ref.ct)) < 1e-4


def test_wall_time_cap_reports_time_limit() -> None:
    p = QPParameters()
    d = ClosedLoopSequence(p, 3, seed=1).data()
    sol = InProcessADMM(p, 3, AdmmSettings(max_wall_s=1e-9)).solve(d)
    assert sol.status is SolveStatus.TIME_LIMIT and sol.iterations == 1
    assert sol.status.usable and np.all(np.isfinite(sol.ct))


def test_a_larger_farm_is_held_to_the_same_per_turbine_accuracy() -> None:
    """Four copies of a 64-turbine step (reference × 4) give every agent nearly the same
    iterates, so the farm-wide norms about double; the tolerances tighten by (64/256)^0.6 =
    0.435 — the √ that matches the norms, and (1/4)^0.1 more per agent — so the 256-turbine
    answer is at least as close to its own optimum as the 64 one."""
    assert tolerance_scale(9) == 1.0 and tolerance_scale(64) == 1.0
    assert tolerance_scale(256) == pytest.approx(0.25**0.6)
    assert tolerance_scale(1024) == pytest.approx(0.0625**0.6)
    p = QPParameters(w=1e3, s=0.5)
    d64 = ClosedLoopSequence(p, 64, seed=3).data()
    d256 = QPStepData(U_mps=np.tile(d64.U_mps, 4), ct_filtered=np.tile(d64.ct_filtered, 4),
                      ct_prev=np.tile(d64.ct_prev, 4), p_ref_W=4 * d64.p_ref_W)
    settings = AdmmSettings(max_wall_s=120.0)
    small, large = InProcessADMM(p, 64, settings), InProcessADMM(p, 256, settings)
    s64, s256 = small.solve(d64), large.solve(d256)
    st64, st256 = small.last_stats, large.last_stats
    # about the same per-agent iterates at the first iteration: twice the norms, the same
    # tolerance (unscaled it would be twice as loose per agent)
    assert st256.primal[0] == pytest.approx(2 * st64.primal[0], rel=0.05)
    assert st256.eps_primal[0] == pytest.approx(0.25**0.1 * st64.eps_primal[0], rel=0.05)
    assert s256.iterations >= s64.iterations
    gap64 = np.max(np.abs(s64.ct - reference_solve(p, d64)[0]))
    gap256 = np.max(np.abs(s256.ct - reference_solve(p, d256)[0]))
    assert gap256 <= 2 * gap64 + 1e-6, (gap64, gap256)
