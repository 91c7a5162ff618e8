"""The paper's turbine (plant.turbines.model = "rotor"): tables, tracking, limits, snapshots."""

from __future__ import annotations

import numpy as np
import pytest

from plant.farm import WindFarm
from plant.rotor import NREL5MW_CP_MAX, disk_tables, greedy_ct_prime, induction, nrel5mw_cp

RPM = 2 * np.pi / 60


def test_cp_table_peaks_where_the_nrel_5mw_rotor_does():
    lam = np.linspace(4.0, 11.0, 7001)
    cp = nrel5mw_cp(lam, np.zeros_like(lam))
    assert cp.max() == pytest.approx(NREL5MW_CP_MAX, rel=1e-4)
    assert lam[np.argmax(cp)] == pytest.approx(7.55, abs=0.01)
    assert np.all(nrel5mw_cp(np.full(5, 7.55), np.array([2.0, 5, 10, 20, 30])) < cp.max())


def test_disk_coefficients_follow_momentum_theory():
    a = induction(np.array([0.1, 0.3, 0.482]))
    np.testing.assert_allclose(4 * a * (1 - a) ** 2, [0.1, 0.3, 0.482], rtol=1e-9)
    cpp, ctp = disk_tables()
    pts = np.array([[6.0, 0.0], [10.0, 0.0], [12.0, 4.0], [15.0, 10.0]])
    np.testing.assert_allclose(cpp(pts), ctp(pts), rtol=1e-9)  # C'_P = C'_T
    assert greedy_ct_prime() == pytest.approx(0.87, abs=0.01)


def _farm(make_plant, u=9.0):
    cfg = make_plant(x=[600.0, 1230.0], y=[610.0, 610.0], site={"u_inf": u},
                     turbines={"model": "rotor", "rated_power_W": 5e6})
    return WindFarm(cfg)


def test_rotor_tracks_a_derated_setpoint_within_its_limits(make_plant):
    farm = _farm(make_plant)
    for _ in range(150):
        m = farm.step_power(np.array([1.0e6, 0.6e6]))
    np.testing.assert_allclose(m.power_W, [1.0e6, 0.6e6], rtol=1e-3)
    assert np.all(farm.rotor.omega <= 12.1 * RPM * 1.01)
    # greedy: the MPPT torque law caps the command; the rotor settles near its best λ
    for _ in range(300):
        m = farm.step_power(np.array([1e9, 1e9]))
    assert np.all(farm.rotor.beta_deg < 0.5)
    assert m.ct_applied[0] == pytest.approx(greedy_ct_prime(), rel=0.05)
    assert np.all(m.power_W > 1.6e6 * np.array([1.0, 0.2]))


def test_rotor_holds_rated_power_and_speed_in_strong_wind(make_plant):
    farm = _farm(make_plant, u=16.0)
    for _ in range(200):
        m = farm.step_power(np.array([1e9, 1e9]))
    assert m.power_W[0] == pytest.approx(5e6, rel=0.01)
    assert farm.rotor.beta_deg[0] > 5.0
    assert farm.rotor.omega[0] == pytest.approx(12.1 * RPM, rel=0.02)


def test_snapshot_continues_exactly(make_plant):
    a = _farm(make_plant)
    for _ in range(30):
        a.step_power(np.array([1.2e6, 0.7e6]))
    b = _farm(make_plant)
    b.restore(a.snapshot())
    for _ in range(5):
        ma, mb = a.step_power(np.array([1.0e6, 0.9e6])), b.step_power(np.array([1.0e6, 0.9e6]))
    np.testing.assert_array_equal(ma.power_W, mb.power_W)
    np.testing.assert_array_equal(a.rotor.beta_deg, b.rotor.beta_deg)
