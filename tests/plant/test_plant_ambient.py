"""Ambient turbulence: IEC Kaimal spectrum and exponential coherence, convected to every rotor."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from plant.ambient import AmbientTurbulence, iec_coherence, kaimal_spectrum, synthesise
from plant.farm import WindFarm
from wfdmpc.config.ambient import AmbientConfig

Y_M = np.linspace(0.0, 1500.0, 31)  # 50 m spacing
U, TI = 9.0, 0.1


def _field(seed: int = 5, period_s: float = 65536.0) -> np.ndarray:
    return synthesise(Y_M, U, TI * U, AmbientConfig(period_s=period_s), 1.0, seed)


def test_intensity_and_zero_mean():
    g = _field()
    assert np.std(g) == pytest.approx(TI * U, rel=0.05)
    assert abs(np.mean(g)) < 0.03 * TI * U


def test_spectrum_is_kaimal():
    cfg = AmbientConfig()
    g = _field()
    f, S = welch(g, fs=1.0, nperseg=1024, axis=0)
    S_mean = S.mean(axis=1)
    band = (f > 0.005) & (f < 0.3)
    target = kaimal_spectrum(f[band], TI * U, cfg.integral_length_m, U)
    # the resolved band holds σ², so the target is scaled by the band's share of the variance
    ff = np.fft.rfftfreq(65536, 1.0)[1:-1]
    full = kaimal_spectrum(ff, TI * U, cfg.integral_length_m, U)
    target *= (TI * U) ** 2 / (np.sum(full) * ff[0])
    ratio = S_mean[band] / target
    assert np.all((ratio > 0.7) & (ratio < 1.3)), ratio


def test_lateral_correlation_follows_the_coherence():
    cfg = AmbientConfig()
    g = _field()
    ff = np.fft.rfftfreq(65536, 1.0)[1:-1]
    S = kaimal_spectrum(ff, 1.0, cfg.integral_length_m, U)
    for k in (1, 2, 4, 8):  # 50 .. 400 m apart
        dy = 50.0 * k
        theory = np.sum(S * iec_coherence(np.array(dy), ff, U, cfg.coherence_decrement,
                                          cfg.coherence_length_m)) / np.sum(S)
        measured = np.mean([np.corrcoef(g[:, j], g[:, j + k])[0, 1] for j in range(0, 20, 3)])
        assert measured == pytest.approx(theory, abs=0.05), dy


def test_frozen_field_reaches_a_downstream_rotor_delayed_by_x_over_u():
    rows = np.array([10, 10])
    x = np.array([400.0, 1300.0])
    amb = AmbientTurbulence(Y_M, U, TI, AmbientConfig(), seed=3, h_s=1.0, rows=rows,
                            x_cells_m=x)
    delay = (x[1] - x[0]) / U  # 100 s
    for t in (700.0, 733.5, 1500.0):
        assert amb.at_cells(t + delay)[1] == pytest.approx(amb.at_cells(t)[0], abs=1e-12)


def test_same_seed_same_field_other_seed_other_field():
    a, b, c = _field(1, 4096.0), _field(1, 4096.0), _field(2, 4096.0)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.3


def _column_change_std(make_plant, model: str) -> np.ndarray:
    cfg = make_plant(x=[400.0, 1030.0, 1660.0], y=[600.0] * 3,
                     mesh={"Lx": 2500.0, "Ly": 1200.0, "Nx": 101, "Ny": 41},
                     site={"u_inf": U, "turbulence_intensity": TI, "turbulence_model": model,
                           "turbulence_seed": 4})
    farm = WindFarm(cfg)
    U_disk = []
    for _ in range(400):
        U_disk.append(farm.step_ct(1.5).U_disk_mps)
    return np.std(np.diff(np.asarray(U_disk)[150:], axis=0), axis=0)


def test_ambient_reaches_every_column_inflow_does_not(make_plant):
    inflow = _column_change_std(make_plant, "inflow")
    ambient = _column_change_std(make_plant, "ambient")
    assert inflow[2] < 0.5 * inflow[0]  # the 2-D solver damps the inflow's fluctuations
    assert ambient[2] > 0.7 * ambient[0]  # the convected field does not fade
