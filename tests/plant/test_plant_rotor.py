"""The paper's turbine (plant.turbines.model = "rotor"): tables, tracking, limits, snapshots."""

from __future__ import annotations

import numpy as np
import pytest

from plant.bem import induction_from_thrust
from plant.farm import WindFarm
from plant.rotor import (
    disk_tables,
    greedy_ct_prime,
    greedy_point,
    greedy_thrust_ct_prime,
    nrel5mw_cp,
    nrel5mw_ct,
)

RPM = 2 * np.pi / 60


def test_cp_table_peaks_where_the_nrel_5mw_rotor_does():
    """Jonkman et al. 2009 §7.3: peak C_P 0.482 at λ = 7.55, β = 0 (our BEM: 0.493 at 7.8)."""
    lam, cp_max, ct_opt = greedy_point()
    assert 0.48 <= cp_max <= 0.495
    assert 7.4 <= lam <= 8.0
    assert 0.75 <= ct_opt <= 0.85
    assert np.all(nrel5mw_cp(np.full(5, lam), np.array([2.0, 5, 10, 20, 30])) < cp_max)


def test_disk_coefficients_follow_from_thrust_and_induction():
    """C'_T = C_T/(1 − a)², C'_P = C_P/(1 − a)³ at λ' = λ/(1 − a), a from C_T by momentum
    theory (Buhl above a = 0.4); the rotor's losses make C'_P < C'_T."""
    cpp, ctp = disk_tables()
    lam = np.array([5.0, 7.55, 9.0, 11.0, 12.0])
    for beta in (0.0, 4.0, 10.0):
        b = np.full_like(lam, beta)
        cp, ct = nrel5mw_cp(lam, b), nrel5mw_ct(lam, b)
        a = induction_from_thrust(ct)
        pts = np.column_stack([lam / (1 - a), b])
        ok = (ct > 0.05) & (cp > 0.05)  # away from the zero crossings the grid cuts
        np.testing.assert_allclose(ctp(pts)[ok], (ct / (1 - a) ** 2)[ok], rtol=0.01)
        np.testing.assert_allclose(cpp(pts)[ok], (cp / (1 - a) ** 3)[ok], rtol=0.01)
    zero = np.column_stack([lam / (1 - induction_from_thrust(nrel5mw_ct(lam, 0 * lam))),
                            0 * lam])
    assert np.all(cpp(zero) < ctp(zero))
    assert greedy_ct_prime() == pytest.approx(1.33, abs=0.03)
    assert greedy_thrust_ct_prime() == pytest.approx(1.57, abs=0.03)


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
    assert m.ct_applied[0] == pytest.approx(greedy_thrust_ct_prime(), rel=0.05)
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


def _thrust_over_power(farm, m):
    """C'_T over the disk power coefficient the electrical power stands for, P/(η κ_P U_d³):
    C'_T/C'_P = 1/(rotor efficiency) ≥ 1 by energy conservation; the 5-MW's losses (drag, tip
    and hub) keep it below 1.5 where it operates."""
    eta = farm.config.turbines.rotor.generator_efficiency
    return m.ct_applied / (m.power_W / (eta * farm.kappa_P * m.U_disk_mps**3))


def test_waked_rotor_tracks_a_derated_setpoint_with_thrust_that_follows_its_power(make_plant):
    """The farm controller's model of a turbine is P = κ_P ĉ U³, F = κ_F ĉ U² with one ĉ (its
    filters' shape state takes the ratio of the two): a rotor turbine's thrust must follow its
    power, C'_T within the rotor's loss ratio of C'_P, also for the waked turbine (here at
    U_d ≈ 3–4 m/s, held near its lowest speed), once the setpoint has settled."""
    farm = _farm(make_plant)
    m = _greedy(farm)
    assert 2.5 < m.U_disk_mps[1] < 7.0  # the second turbine stands in the first one's wake
    target = 0.5 * m.power_W
    for _ in range(60):
        m = farm.step_power(target)
    np.testing.assert_allclose(m.power_W, target, rtol=0.02)
    ratio = _thrust_over_power(farm, m)
    assert np.all((ratio >= 1.0) & (ratio <= 1.5)), ratio


def test_rotor_thrust_follows_a_setpoint_step_within_the_controllers_response_time(make_plant):
    """3 τ after a step of P* (τ = 5 s, the response the farm controller plans with) the
    rotor's thrust stands for its new power (C'_T within its loss ratio of C'_P), not tens of
    seconds later as when the rotor sheds the surplus only by running up to its rated speed
    (the first version: C'_T still near greedy, ≈ 2 × the C'_P of 0.6 of greedy power)."""
    farm = _farm(make_plant)
    m0 = _greedy(farm)
    target = 0.6 * m0.power_W
    for _ in range(15):
        m = farm.step_power(target)
    # the power reference follows P* through the lag τ: e^-3 of the step (0.4) is left
    np.testing.assert_allclose(m.power_W, target, rtol=0.06)
    ratio = _thrust_over_power(farm, m)
    assert np.all((ratio >= 1.0) & (ratio <= 1.5)), ratio


def test_rotor_given_zero_keeps_its_lowest_ct_so_its_readings_still_tell_the_wind(make_plant):
    """P* = 0 must not idle the rotor into zero power and zero thrust (no filter can then tell
    U, and the controller's P* = κ_P Û³ c stays 0: the farm locks out); like the lag turbine it
    holds C'_T,min: power η κ_P C'_T,min U_d³, and thrust at least κ_F C'_T,min U_d²."""
    farm = _farm(make_plant)
    _greedy(farm)
    for _ in range(240):  # the second rotor's wake recovers over ~100 s
        m = farm.step_power(np.zeros(2))
    t = farm.config.turbines
    eta = t.rotor.generator_efficiency
    np.testing.assert_allclose(m.power_W, eta * farm.kappa_P * t.ct_min * m.U_disk_mps**3,
                               rtol=0.02)
    assert np.all((m.ct_applied >= t.ct_min) & (m.ct_applied <= 1.5 * t.ct_min))
    assert np.all(farm.rotor.omega >= farm.config.turbines.rotor.min_rotor_speed_rpm * RPM * 0.99)


def test_snapshot_of_another_rotor_model_or_table_version_is_refused(make_plant):
    a = _farm(make_plant)
    a.step_power(np.array([1e6, 1e6]))
    snap = a.snapshot()
    snap["rotor_model_version"] = np.array(-1)
    with pytest.raises(ValueError, match="rotor model version"):
        _farm(make_plant).restore(snap)
    snap = a.snapshot()
    snap["rotor_table_version"] = np.array(-1)
    with pytest.raises(ValueError, match="BEM table version"):
        _farm(make_plant).restore(snap)


def test_cp_table_keeps_the_nrel_5mw_plateau_where_waked_rotors_run():
    """NREL's CCBlade table of the 5-MW rotor (ROSCO, Test_Cases/NREL-5MW/Cp_Ct_Cq.NREL5MW.txt,
    β = 0) has C_P 0.44, 0.41, 0.38 at λ = 10, 11, 12 (Heier's fit, the first release's table,
    gave 0.22 at λ = 11); the 5-MW cuts in at 3 m/s at its lowest speed 6.9 rpm, i.e. at
    λ ≈ 15, so its C_P must stay positive up to there. (Was a strict xfail until the BEM.)"""
    lam = np.array([10.0, 11.0, 12.0])
    np.testing.assert_allclose(nrel5mw_cp(lam, np.zeros(3)), [0.440, 0.414, 0.381], atol=0.02)
    assert nrel5mw_cp(np.array([15.0]), np.zeros(1))[0] > 0.1
