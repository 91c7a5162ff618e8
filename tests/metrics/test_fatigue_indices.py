"""Paper eqs. 14–15, RMS tracking and constraint counts on hand-computed series."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.metrics import (
    ct_bound_violations,
    ct_rate_violations,
    dynamic_load_N,
    load_equalisation_N,
    rms_tracking_error_W,
)


def test_constant_thrust_has_no_dynamic_load():
    F = np.full((50, 3), 4e5)
    dF, dF_i = dynamic_load_N(F)
    assert dF == 0.0 and np.all(dF_i == 0.0)
    eF, _ = load_equalisation_N(F)
    assert eF == 0.0


def test_ramp_dynamic_load_is_its_slope_per_step():
    slopes = np.array([100.0, -250.0, 0.0])  # N per step
    F = 3e5 + np.arange(31)[:, None] * slopes[None, :]
    dF, dF_i = dynamic_load_N(F)
    assert dF_i == pytest.approx(np.abs(slopes), rel=1e-12)
    assert dF == pytest.approx(350.0, rel=1e-12)


def test_alternating_series_dF_uses_the_differences():
    # F = 0, a, 0, a, …: every difference is ±a, so dF = a
    a = 7.0
    F = (np.arange(10) % 2 * a)[:, None]
    assert dynamic_load_N(F)[0] == pytest.approx(a)


def test_two_turbines_around_their_mean_give_eF_two_a():
    a = 1.5e4
    t = np.arange(100)
    mean = 3e5 + 1e3 * np.sin(0.1 * t)
    F = np.stack([mean + a, mean - a], axis=1)
    eF, eF_i = load_equalisation_N(F)
    assert eF_i == pytest.approx([a, a], rel=1e-12)
    assert eF == pytest.approx(2 * a, rel=1e-12)


def test_eF_against_direct_formula_on_random_data():
    rng = np.random.default_rng(0)
    F = rng.normal(3e5, 2e4, size=(200, 5))
    _, eF_i = load_equalisation_N(F)
    for i in range(5):
        dev = [F[t, i] - np.mean(F[t]) for t in range(200)]
        assert eF_i[i] == pytest.approx(np.sqrt(np.mean(np.square(dev))), rel=1e-12)


def test_rms_tracking_error():
    P = np.full((20, 4), 1e6)
    ref = np.full(20, 4e6)
    assert rms_tracking_error_W(P, ref) == 0.0
    ref[::2] += 3e5
    ref[1::2] -= 3e5
    assert rms_tracking_error_W(P, ref) == pytest.approx(3e5, rel=1e-12)


def test_constraint_counts_with_tolerance():
    c = np.full((5, 3), 1.0)
    c[1, 0] = 2.0 + 1e-12  # at the bound up to solver round-off: fine
    c[2, 1] = 2.01  # above
    c[3, 2] = 0.05  # below
    assert ct_bound_violations(c, 0.1, 2.0) == 2
    r = np.array([[0.1], [0.3], [0.5 + 1e-3], [0.5], [0.5]])
    # |Δc| = 0.2 (0.30000000000000004 − 0.1 in floating point), 0.201, 0.001, 0
    assert ct_rate_violations(r, 0.2) == 1


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match=r"F_N must have shape \(T, N\)"):
        dynamic_load_N(np.ones(5))
    with pytest.raises(ValueError, match="at least 2 time steps"):
        dynamic_load_N(np.ones((1, 3)))
    with pytest.raises(ValueError, match=r"p_ref_W must have shape \(4,\)"):
        rms_tracking_error_W(np.ones((4, 2)), np.ones(3))
    with pytest.raises(ValueError, match="non-finite"):
        load_equalisation_N(np.array([[1.0, np.nan]]))
