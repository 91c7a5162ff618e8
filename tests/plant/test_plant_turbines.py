"""Turbines: power and thrust formulas, rotor force, rated cap, lag, P* → C'_T, snapshots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.farm import WindFarm

TWO_ROTORS = dict(x=[500.0, 1300.0], y=[610.0, 600.0])


def _rotor_cells(farm):
    """Rotor cells found independently, WFSim's way: argmin over the primary nodes."""
    g, t = farm.grid, farm.config.turbines
    cells = []
    for x, y in zip(t.x, t.y, strict=True):
        col = int(np.argmin(np.abs(g.x_m - x)))
        lo = int(np.argmin(np.abs(g.y_m - (y - t.diameter / 2))))
        hi = int(np.argmin(np.abs(g.y_m - (y + t.diameter / 2))))
        cells.append((col, np.arange(lo, hi + 1)))
    return cells


def test_power_and_thrust_follow_the_formulas(make_plant):
    config = make_plant(**TWO_ROTORS, turbines={"powerscale": 0.93, "forcescale": 1.7})
    farm = WindFarm(config, lag=False)
    ct = np.array([1.8, 1.1])
    for _ in range(60):
        farm.step_ct(ct)
    u, v = farm.u_mps, farm.v_mps  # copies: the step below advances the flow in place
    m_now = farm.measure()
    m_step = farm.step_ct(ct)  # the step's power is extracted with the start-of-step speeds
    rho_air_kgm3, D, t = config.site.rho_air_kgm3, config.turbines.diameter, config.turbines
    area = math.pi * D**2 / 4
    assert farm.kappa_P == pytest.approx(0.93 * 0.5 * rho_air_kgm3 * area)
    assert farm.kappa_F == pytest.approx(0.5 * rho_air_kgm3 * area)
    for k, (col, rows) in enumerate(_rotor_cells(farm)):
        U = np.hypot(u[col, rows], 0.5 * (v[col, rows] + v[col, rows + 1]))
        P = t.powerscale * 0.5 * rho_air_kgm3 * area * ct[k] * np.mean(U**3)
        F = 0.5 * rho_air_kgm3 * area * ct[k] * np.mean(U**2)
        for m in (m_now, m_step):
            assert m.power_W[k] == pytest.approx(P, rel=1e-12)
            assert m.thrust_N[k] == pytest.approx(F, rel=1e-12)
            assert m.U_disk_mps[k] == pytest.approx(np.mean(U**3) ** (1 / 3), rel=1e-12)
        assert P == pytest.approx(farm.kappa_P * ct[k] * m_now.U_disk_mps[k] ** 3, rel=1e-12)
    assert m_step.time_s == pytest.approx(m_now.time_s + config.time.h)


def test_rotor_force_on_the_flow(make_plant):
    config = make_plant(**TWO_ROTORS, turbines={"forcescale": 1.9})
    farm = WindFarm(config, lag=False)
    for _ in range(20):
        farm.step_ct(2.0)
    sample = farm.rotors.sample(farm.flow.u, farm.flow.v)
    force = farm.rotors.force_field(sample, np.array([2.0, 1.0]))
    rho_air_kgm3, dy = config.site.rho_air_kgm3, farm.grid.dy_m
    for k, (col, rows) in enumerate(_rotor_cells(farm)):
        u, v = farm.flow.u, farm.flow.v
        U2 = u[col, rows] ** 2 + (0.5 * (v[col, rows] + v[col, rows + 1])) ** 2
        expected = -1.9 * 0.5 * rho_air_kgm3 * (2.0, 1.0)[k] * U2 * dy  # N per m of depth, per cell
        np.testing.assert_allclose(force[col, rows], expected, rtol=1e-12)
    assert np.count_nonzero(force) == sum(len(r) for _, r in _rotor_cells(farm))


def test_rated_cap_limits_reported_and_available_power(make_plant):
    config = make_plant(**TWO_ROTORS, site={"u_inf": 12.0}, turbines={"rated_power_W": 5e6})
    farm = WindFarm(config, lag=False)
    for _ in range(80):
        m = farm.step_ct(2.0)
    raw = farm.kappa_P * 2.0 * m.U_disk_mps**3
    assert raw[0] > 5e6  # the free-stream rotor is above rated: the cap is active
    np.testing.assert_allclose(m.power_W, np.minimum(raw, 5e6), rtol=1e-12)
    avail = farm.available_power_W()
    U_now = farm.measure().U_disk_mps
    np.testing.assert_allclose(avail, np.minimum(farm.kappa_P * 2.0 * U_now**3, 5e6), rtol=1e-12)
    # the turbine-level controller never commands more than rated
    ct = farm.ct_command_from_power(np.array([9e6, 9e6]))
    assert np.all(farm.kappa_P * ct * U_now**3 <= 5e6 * (1 + 1e-12))
    # rated_power_W = 0 disables the cap
    uncapped = WindFarm(make_plant(**TWO_ROTORS, site={"u_inf": 12.0},
                                   turbines={"rated_power_W": 0.0}), lag=False)
    for _ in range(80):
        m0 = uncapped.step_ct(2.0)
    assert m0.power_W[0] == pytest.approx(raw[0], rel=1e-12)


def test_first_order_ct_lag(make_plant):
    config = make_plant(turbines={"ct_initial": 2.0, "tau_s": 5.0}, time={"h": 1.0})
    farm = WindFarm(config, lag=True)
    a = math.exp(-1.0 / 5.0)
    for k in range(1, 16):
        m = farm.step_ct(1.0)
        assert m.ct_command[0] == 1.0
        assert m.ct_applied[0] == pytest.approx(1.0 + a**k, rel=1e-13)
    # lag=False applies the command at once; tau = 0 means no lag either
    assert WindFarm(config, lag=False).step_ct(1.0).ct_applied[0] == 1.0
    no_tau = WindFarm(make_plant(turbines={"tau_s": 0.0}), lag=True)
    assert no_tau.step_ct(0.7).ct_applied[0] == 0.7


def test_power_setpoint_is_delivered_through_the_conversion(make_plant):
    farm = WindFarm(make_plant(**TWO_ROTORS), lag=False)
    for _ in range(60):
        farm.step_ct(2.0)
    avail = farm.available_power_W()
    target = np.array([0.6, 0.8]) * avail
    m = farm.step_power(target)
    # within [ct_min, ct_max] the step extracts exactly P* (same rotor speeds, no lag)
    np.testing.assert_allclose(m.power_W, target, rtol=1e-12)
    assert np.all(m.ct_command < 2.0) and np.all(m.ct_command > 0.1)
    # beyond the range the command is clipped
    ct = farm.ct_command_from_power(np.array([1e9, 0.0]))
    assert ct.tolist() == [farm.config.turbines.ct_max, farm.config.turbines.ct_min]


def test_power_setpoint_through_the_lag_matches_the_qp_model(make_plant):
    farm = WindFarm(make_plant(**TWO_ROTORS), lag=True)
    for _ in range(30):
        farm.step_ct(2.0)
    before = farm.measure()
    target = 0.5 * farm.available_power_W()
    c = farm.ct_command_from_power(target)
    np.testing.assert_allclose(farm.kappa_P * c * before.U_disk_mps**3, target, rtol=1e-12)
    m = farm.step_power(target)
    a = math.exp(-farm.config.time.h / farm.config.turbines.tau_s)
    np.testing.assert_allclose(m.ct_applied, a * before.ct_applied + (1 - a) * c, rtol=1e-13)
    np.testing.assert_allclose(m.power_W, farm.kappa_P * m.ct_applied * before.U_disk_mps**3,
                               rtol=1e-12)


def test_snapshot_restore_continues_identically(make_plant):
    config = make_plant(**TWO_ROTORS, site={"turbulence_intensity": 0.1})
    farm = WindFarm(config, lag=True)
    for _ in range(10):
        farm.step_ct(np.array([1.5, 1.0]))
    snap = farm.snapshot()
    ahead = [farm.step_ct(np.array([1.2, 1.9])) for _ in range(5)]
    other = WindFarm(config, lag=True)
    other.restore(snap)
    again = [other.step_ct(np.array([1.2, 1.9])) for _ in range(5)]
    for a, b in zip(ahead, again, strict=True):
        assert a.time_s == b.time_s and a.u_inflow_mps == b.u_inflow_mps
        np.testing.assert_array_equal(a.power_W, b.power_W)
        np.testing.assert_array_equal(a.ct_applied, b.ct_applied)


@pytest.mark.parametrize("bad", [np.nan, -0.5, [1.0, 2.0, 3.0], np.inf])
def test_bad_commands_are_refused(make_plant, bad):
    farm = WindFarm(make_plant(**TWO_ROTORS))
    with pytest.raises(ValueError, match="ct_command"):
        farm.step_ct(bad)
    with pytest.raises(ValueError, match="power_setpoint_W"):
        farm.step_power(bad)
