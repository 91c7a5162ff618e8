"""Inflow turbulence: reproducible from the seed, with the requested σ and correlations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.farm import WindFarm
from plant.inflow import InflowTurbulence

Y_M = np.linspace(0.0, 3000.0, 61)  # 50 m spacing


def _series(seed, steps, intensity=0.1, T=30.0, L=300.0, u=9.0):
    gen = InflowTurbulence(Y_M, u, intensity, T, L, seed, 1.0)
    out = np.empty((steps, len(Y_M)))
    for k in range(steps):
        gen.advance()
        out[k] = gen.u_mps()
    return out


def test_same_seed_same_inflow_other_seed_other_inflow():
    a, b, c = _series(7, 50), _series(7, 50), _series(8, 50)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1


def test_requested_intensity_and_correlations():
    u, ti, T, L = 9.0, 0.1, 30.0, 300.0
    series = _series(3, 30000, ti, T, L, u)  # 1000 correlation times
    fluct = series - u
    # σ at every node is ti·u; ~2500 independent samples pool to a ~1.5 % standard error
    assert np.sqrt(np.mean(fluct**2)) == pytest.approx(ti * u, rel=0.04)
    assert np.mean(fluct) == pytest.approx(0.0, abs=0.06 * ti * u)  # ~3 standard errors
    # temporal autocorrelation exp(-lag/T); lateral correlation exp(-|dy|/L)
    z = fluct / (ti * u)
    lag = round(T)
    r_t = np.mean(z[lag:] * z[:-lag])
    assert r_t == pytest.approx(math.exp(-1.0), abs=0.06)
    shift = round(L / (Y_M[1] - Y_M[0]))
    r_y = np.mean(z[:, shift:] * z[:, :-shift])
    assert r_y == pytest.approx(math.exp(-1.0), abs=0.06)


def test_farm_inflow_is_reproducible_and_fluctuates(make_plant):
    config = make_plant(site={"turbulence_intensity": 0.1, "turbulence_seed": 11})
    runs = []
    for _ in range(2):
        farm = WindFarm(config, lag=False)
        runs.append([farm.step_ct(1.5) for _ in range(40)])
    np.testing.assert_array_equal([m.power_W for m in runs[0]], [m.power_W for m in runs[1]])
    inflow = np.array([m.u_inflow_mps for m in runs[0]])
    assert inflow.std() > 0.01 and abs(inflow.mean() - 8.0) < 1.0
    steady = WindFarm(make_plant(), lag=False)
    assert all(steady.step_ct(1.5).u_inflow_mps == 8.0 for _ in range(3))
