"""Damage-equivalent loads: closed forms for a cosine and the ASTM E1049 example."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.metrics import damage_equivalent_load_N


@pytest.mark.parametrize("m", [4, 10])
def test_cosine_gives_K_cycles_of_range_2A(m):
    A, period_s, K, h = 2e4, 20.0, 10, 1.0
    t = np.arange(0.0, K * period_s + h / 2, h)  # peaks and valleys are sampled exactly
    F = (3e5 + A * np.cos(2 * np.pi * t / period_s))[:, None]
    n_eq = K * period_s  # (T − 1)·h seconds
    expected = (K * (2 * A) ** m / n_eq) ** (1 / m)
    assert damage_equivalent_load_N(F, h, m)[0] == pytest.approx(expected, rel=1e-12)


def test_astm_e1049_example():
    # ASTM E1049-85 Fig. 6 series; rainflow result: ranges 3 (½), 4 (1½), 6 (½), 8 (1), 9 (½)
    series = np.array([-2, 1, -3, 5, -1, 3, -4, 4, -2], dtype=float)[:, None]
    m, h = 4, 1.0
    damage = 0.5 * 3**m + 1.5 * 4**m + 0.5 * 6**m + 1.0 * 8**m + 0.5 * 9**m
    expected = (damage / 8.0) ** (1 / m)
    assert damage_equivalent_load_N(series, h, m)[0] == pytest.approx(expected, rel=1e-12)


def test_del_is_linear_in_amplitude_and_blind_to_mean_and_constant():
    rng = np.random.default_rng(1)
    F = np.cumsum(rng.normal(size=(300, 2)), axis=0)
    base = damage_equivalent_load_N(F, 1.0, 10)
    assert damage_equivalent_load_N(3.0 * F + 5e5, 1.0, 10) == pytest.approx(3.0 * base)
    assert damage_equivalent_load_N(np.full((10, 2), 4e5), 1.0, 4).tolist() == [0.0, 0.0]


def test_longer_window_of_same_cycles_lowers_the_1hz_equivalent():
    # same 10 cycles counted over twice the seconds (h = 2 s): DEL falls by 2^(1/m)
    t = np.arange(0, 201)
    F = np.cos(2 * np.pi * t / 20.0)[:, None]
    ratio = damage_equivalent_load_N(F, 1.0, 4)[0] / damage_equivalent_load_N(F, 2.0, 4)[0]
    assert ratio == pytest.approx(2 ** 0.25, rel=1e-12)
