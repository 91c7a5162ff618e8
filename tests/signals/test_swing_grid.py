"""Swing-equation grid: exact integration against an independent ODE solve and the analytic
steady state and initial RoCoF; PMU noise statistics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wfdmpc.signals import SwingGrid, pmu_frequency_Hz

GRID = SwingGrid(f0_Hz=50.0, inertia_H_s=5.0, damping_pu=1.0, droop_R_pu=0.05,
                 governor_tau_s=8.0)


def _ode_reference(grid: SwingGrid, t_eval, event_s, loss_pu):
    """The same model written out as ODEs and solved by a tight adaptive RK (independent)."""

    def rhs(t, x):
        dw, pm = x
        p_loss = loss_pu if t >= event_s else 0.0
        return [(pm - p_loss - grid.damping_pu * dw) / (2 * grid.inertia_H_s),
                (-dw / grid.droop_R_pu - pm) / grid.governor_tau_s]

    after = t_eval[t_eval >= event_s]
    sol = solve_ivp(rhs, (event_s, after[-1]), [0.0, 0.0], t_eval=after, rtol=1e-11,
                    atol=1e-14, method="DOP853", max_step=0.05)
    f = np.full(t_eval.size, grid.f0_Hz)
    f[t_eval >= event_s] = grid.f0_Hz * (1 + sol.y[0])
    return f


@pytest.mark.parametrize("event_s", [10.0, 10.05])  # on a sample, and inside an interval
def test_exact_integration_matches_independent_ode_solve(event_s):
    t = np.arange(0, 120, 0.1)
    f = GRID.frequency_Hz(t, event_s, 0.05)
    ref = _ode_reference(GRID, t, event_s, 0.05)
    assert np.max(np.abs(f - ref)) < 1e-8
    assert np.all(f[t < event_s] == 50.0)


def test_steady_state_deviation_matches_analytic_formula():
    t = np.arange(0, 400, 0.1)
    f = GRID.frequency_Hz(t, 0.0, 0.05)
    expected = -0.05 / (1.0 + 1 / 0.05) * 50.0  # −ΔP/(D + 1/R)·f0 = −0.119 Hz
    assert GRID.steady_state_deviation_Hz(0.05) == pytest.approx(expected, rel=1e-12)
    assert f[-1] - 50.0 == pytest.approx(expected, abs=1e-9)


def test_initial_rocof_matches_analytic_value():
    dt = 1e-4
    t = np.arange(0, 0.01, dt)
    f = GRID.frequency_Hz(t, 0.0, 0.05)
    rocof = (f[1] - f[0]) / dt
    assert GRID.initial_rocof_Hz_per_s(0.05) == pytest.approx(-0.25, rel=1e-12)
    assert rocof == pytest.approx(-0.25, rel=1e-3)


def test_nadir_is_below_the_settled_frequency_and_realistic():
    t = np.arange(0, 100, 0.01)
    f = SwingGrid(governor_tau_s=1.0).frequency_Hz(t, 0.0, 0.05)  # the scenario default
    settled = 50.0 + GRID.steady_state_deviation_Hz(0.05)
    # 5 % loss, H = 5 s, D = 1, R = 5 %, τ_g = 1 s: nadir 49.80 Hz 1.4 s after the event
    assert f.min() == pytest.approx(49.80, abs=0.01)
    assert 1.0 < t[np.argmin(f)] < 2.0
    assert f.min() < settled - 0.05 and f.max() <= 50.0  # dips, recovers, never over f0
    # a slow single-lag governor (τ_g = 8 s) digs deeper and overshoots above f0
    slow = GRID.frequency_Hz(t, 0.0, 0.05)
    assert slow.min() == pytest.approx(49.55, abs=0.01)
    assert slow.max() > 50.04


def test_no_loss_no_deviation():
    t = np.arange(0, 50, 0.1)
    assert np.all(GRID.frequency_Hz(t, 5.0, 0.0) == 50.0)


def test_pmu_noise_is_gaussian_with_the_given_std_and_seeded():
    t = np.arange(0, 2000, 0.1)
    kw = {"event_time_s": 1e9, "loss_pu": 0.05, "noise_Hz": 0.002}
    a = pmu_frequency_Hz(GRID, t, seed=3, **kw)
    b = pmu_frequency_Hz(GRID, t, seed=3, **kw)
    c = pmu_frequency_Hz(GRID, t, seed=4, **kw)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.std(a - 50.0) == pytest.approx(0.002, rel=0.03)
    assert abs(np.mean(a - 50.0)) < 4 * 0.002 / np.sqrt(t.size)


def test_bad_grid_parameters_are_refused():
    with pytest.raises(ValueError, match="inertia_H_s"):
        SwingGrid(inertia_H_s=0.0)
    with pytest.raises(ValueError, match="damping_pu"):
        SwingGrid(damping_pu=-1.0)
