"""Frequency block (paper eq. 5): signs, units, and the filtered derivative's properties."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wfdmpc.config import FrequencyConfig
from wfdmpc.signals import filtered_derivative, reference_power_W

CFG = FrequencyConfig()
GAINS = {"f0_Hz": CFG.f0_Hz, "K_D_W_per_Hz": CFG.K_D_W_per_Hz, "K_I_Ws_per_Hz": CFG.K_I_Ws_per_Hz}


def test_paper_gains_in_si_units():
    # K_D = 50 MW/Hz, K_I = 10 MW·s/Hz, f0 = 50 Hz
    assert (CFG.K_D_W_per_Hz, CFG.K_I_Ws_per_Hz, CFG.f0_Hz) == (50e6, 10e6, 50.0)


def test_under_frequency_asks_for_more_power():
    # 0.1 Hz below nominal at 50 MW/Hz: +5 MW
    p = reference_power_W(80e6, 49.9, 0.0, **GAINS)
    assert float(p) == pytest.approx(85e6, rel=1e-12)
    assert float(reference_power_W(80e6, 50.1, 0.0, **GAINS)) == pytest.approx(75e6, rel=1e-12)


def test_falling_frequency_asks_for_more_power():
    # −0.2 Hz/s at 10 MW·s/Hz: +2 MW; rising frequency: less
    assert float(reference_power_W(80e6, 50.0, -0.2, **GAINS)) == pytest.approx(82e6, rel=1e-12)
    assert float(reference_power_W(80e6, 50.0, 0.2, **GAINS)) == pytest.approx(78e6, rel=1e-12)


def test_nominal_frequency_passes_the_command_through():
    p_cmd = np.array([1e6, 5e7, 9e7])
    assert np.array_equal(reference_power_W(p_cmd, np.full(3, 50.0), np.zeros(3), **GAINS), p_cmd)


def test_derivative_of_ramp_is_its_slope_once_settled():
    dt, tau, slope = 0.1, 1.0, -0.03  # Hz/s
    t = np.arange(0, 60, dt)
    d = filtered_derivative(50.0 + slope * t, dt, tau)
    assert d[0] == 0.0
    assert np.allclose(d[t > 30 * tau], slope, rtol=1e-9)


def test_derivative_of_step_integrates_to_the_step_and_is_causal():
    dt, tau = 0.1, 1.0
    x = np.full(600, 50.0)
    x[100:] = 49.8
    d = filtered_derivative(x, dt, tau)
    assert np.all(d[:100] == 0.0)  # nothing before the step
    assert np.sum(d) * dt == pytest.approx(-0.2, rel=1e-9)
    # peak = (1 − a)·step/dt at the step sample, then decays with exp(−dt/τ)
    a = math.exp(-dt / tau)
    assert d[100] == pytest.approx((1 - a) * -0.2 / dt, rel=1e-12)
    assert d[101] / d[100] == pytest.approx(a, rel=1e-9)


def test_derivative_matches_s_over_tau_s_plus_1_at_low_frequency():
    dt, tau, omega = 0.01, 1.0, 0.5
    t = np.arange(0, 200, dt)
    d = filtered_derivative(np.sin(omega * t), dt, tau)
    late = t > 100
    gain = np.max(np.abs(d[late]))
    assert gain == pytest.approx(omega / math.sqrt(1 + (omega * tau) ** 2), rel=1e-2)


def test_derivative_refuses_bad_arguments():
    with pytest.raises(ValueError, match="tau_s"):
        filtered_derivative(np.ones(3), 0.1, 0.0)
    with pytest.raises(ValueError, match="dt_s"):
        filtered_derivative(np.ones(3), -1.0, 1.0)
    with pytest.raises(ValueError, match="1-D"):
        filtered_derivative(np.ones((2, 2)), 0.1, 1.0)


@pytest.mark.parametrize(("dt_s", "tau_s"), [(0.1, 1.0), (0.001, 0.05), (0.1, 0.01)])
def test_low_pass_is_scipys_first_order_filter_bit_for_bit(dt_s, tau_s):
    """The recursion in plain floats (no scipy.signal import, for start-up time) gives what
    scipy's lfilter gave before, to the last bit, on a random-walk frequency."""
    from scipy.signal import lfilter

    x = 50.0 + 0.01 * np.cumsum(np.random.default_rng(3).standard_normal(5000))
    a = math.exp(-dt_s / tau_s)
    y, _ = lfilter([1.0 - a], [1.0, -a], x[1:], zi=[a * x[0]])
    expected = np.concatenate(([0.0], np.diff(np.concatenate(([x[0]], y))) / dt_s))
    assert np.array_equal(filtered_derivative(x, dt_s, tau_s), expected)
