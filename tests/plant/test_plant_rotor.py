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


def _greedy(farm, steps=250):
    for _ in range(steps):
        m = farm.step_power(np.array([1e9, 1e9]))
    return m


def test_waked_rotor_tracks_a_derated_setpoint_with_thrust_that_matches_its_power(make_plant):
    """The farm controller's model of a turbine is P = κ_P ĉ U³, F = κ_F ĉ U² with one ĉ: a
    rotor turbine's thrust must follow its power (C'_P = C'_T, electrical power η C'_P), also
    for the waked turbine (here at U_d ≈ 5–6 m/s), once the setpoint has settled."""
    farm = _farm(make_plant)
    m = _greedy(farm)
    assert 4.0 < m.U_disk_mps[1] < 7.0  # the second turbine stands in the first one's wake
    target = 0.5 * m.power_W
    for _ in range(60):
        m = farm.step_power(target)
    np.testing.assert_allclose(m.power_W, target, rtol=0.02)
    eta = farm.config.turbines.rotor.generator_efficiency
    ct_from_power = m.power_W / (eta * farm.kappa_P * m.U_disk_mps**3)
    np.testing.assert_allclose(m.ct_applied, ct_from_power, rtol=0.05)


def test_rotor_thrust_follows_a_setpoint_step_within_the_controllers_response_time(make_plant):
    """After a step of P* the rotor's C'_T is within 15 % of the one its new power stands for
    after 3 τ (τ = 5 s, the response the farm controller plans with), not tens of seconds later
    as when the rotor sheds the surplus only by running up to its rated speed."""
    farm = _farm(make_plant)
    m0 = _greedy(farm)
    target = 0.6 * m0.power_W
    for _ in range(15):
        m = farm.step_power(target)
    eta = farm.config.turbines.rotor.generator_efficiency
    ct_target = target / (eta * farm.kappa_P * m.U_disk_mps**3)
    np.testing.assert_allclose(m.ct_applied, ct_target, rtol=0.15)


def test_rotor_given_zero_keeps_its_lowest_ct_so_its_readings_still_tell_the_wind(make_plant):
    """P* = 0 must not idle the rotor into zero power and zero thrust (no filter can then tell
    U, and the controller's P* = κ_P Û³ c stays 0: the farm locks out); like the lag turbine it
    holds C'_T,min: power η κ_P C'_T,min U_d³ and thrust κ_F C'_T,min U_d²."""
    farm = _farm(make_plant)
    _greedy(farm)
    for _ in range(120):
        m = farm.step_power(np.zeros(2))
    t = farm.config.turbines
    eta = t.rotor.generator_efficiency
    # 10 %: the power reference lags U_d by τ while the first rotor's wake recovers
    np.testing.assert_allclose(m.power_W, eta * farm.kappa_P * t.ct_min * m.U_disk_mps**3,
                               rtol=0.1)
    np.testing.assert_allclose(m.ct_applied, t.ct_min, rtol=0.2)
    assert np.all(farm.rotor.omega >= farm.config.turbines.rotor.min_rotor_speed_rpm * RPM * 0.99)


def test_snapshot_of_another_rotor_model_version_is_refused(make_plant):
    a = _farm(make_plant)
    a.step_power(np.array([1e6, 1e6]))
    snap = a.snapshot()
    snap["rotor_model_version"] = np.array(-1)
    with pytest.raises(ValueError, match="rotor model version"):
        _farm(make_plant).restore(snap)


@pytest.mark.xfail(strict=True, reason="issue 11: Heier's fit collapses above λ ≈ 10, where "
                   "waked rotors held at their lowest speed run; a BEM table of the 5-MW blade "
                   "is the fix (results/ablation/README.md)")
def test_cp_table_keeps_the_nrel_5mw_plateau_where_waked_rotors_run():
    """NREL's CCBlade table of the 5-MW rotor (ROSCO, Test_Cases/NREL-5MW/Cp_Ct_Cq.NREL5MW.txt,
    β = 0) has C_P 0.43, 0.40, 0.37 at λ = 10, 11, 12; the 5-MW cuts in at 3 m/s at its lowest
    speed 6.9 rpm, i.e. at λ ≈ 15, so its C_P must stay positive up to there."""
    lam = np.array([10.0, 11.0, 12.0])
    np.testing.assert_allclose(nrel5mw_cp(lam, np.zeros(3)), [0.43, 0.40, 0.37], atol=0.05)
    assert nrel5mw_cp(np.array([15.0]), np.zeros(1))[0] > 0.0
