"""Flow physics: continuity, mass balance, uniform flow, induction, wake recovery, symmetry."""

from __future__ import annotations

import numpy as np
import pytest

import plant.pressure as pressure
from plant.farm import WindFarm
from plant.pressure import divergence


def _run(config, ct, steps, lag=False):
    farm = WindFarm(config, lag=lag)
    m = None
    for _ in range(steps):
        m = farm.step_ct(ct)
    return farm, m


def test_discrete_continuity_holds_every_step(make_plant):
    # two rotors, oblique mean inflow and inflow turbulence: every part of the solver is active
    config = make_plant(x=[500.0, 1300.0], y=[610.0, 560.0],
                        site={"v_inf": 0.4, "turbulence_intensity": 0.1})
    farm = WindFarm(config, lag=False)
    scale = config.site.u_inf * farm.grid.dy_m  # a cell's inflow (m²/s per unit depth)
    for _ in range(40):
        farm.step_ct(2.0)
        assert np.max(np.abs(divergence(farm.flow.u, farm.flow.v, farm.grid))) < 1e-11 * scale
    assert farm.last_stats.residual_u < 1e-8 and farm.last_stats.residual_v < 1e-8


def _fluxes(farm):
    """Inflow, outflow and net side outflow (m²/s per unit depth) of the continuity cells."""
    g, u, v = farm.grid, farm.flow.u, farm.flow.v
    inflow = g.dy_m * u[1, 1:-1].sum()
    outflow = g.dy_m * u[g.Nx - 2, 1:-1].sum()
    k = pressure.CONTINUITY_V_FACTOR * g.dx_m
    side_out = k * (v[1:-1, g.Ny - 2].sum() - v[1:-1, 2].sum())
    return inflow, outflow, side_out


def test_mass_balance_inflow_minus_outflow_is_the_side_flux(make_plant):
    farm, _ = _run(make_plant(), 2.0, 150)
    inflow, outflow, side_out = _fluxes(farm)
    # discrete continuity summed over all cells telescopes to exactly this balance
    assert inflow - outflow == pytest.approx(side_out, rel=1e-9, abs=1e-9 * inflow)
    # the wake displaces a little flow through the open (zero-gradient) sides, nothing more
    assert 0.0 < side_out < 0.02 * inflow


def test_sides_do_not_leak_without_a_rotor_force(make_plant):
    farm, _ = _run(make_plant(), 0.0, 50)
    inflow, outflow, side_out = _fluxes(farm)
    assert abs(side_out) < 1e-10 * inflow and abs(inflow - outflow) < 1e-10 * inflow


def test_uniform_flow_stays_uniform(make_plant):
    config = make_plant(site={"u_inf": 9.5})
    farm, m = _run(config, 0.0, 100)  # C'_T = 0: no rotor force; mixing length is present
    assert np.max(np.abs(farm.flow.u - 9.5)) < 1e-10
    assert np.max(np.abs(farm.flow.v)) < 1e-10
    assert np.max(np.abs(farm.flow.p)) < 1e-8
    assert m.U_disk_mps[0] == pytest.approx(9.5, abs=1e-10)


def _induction(config, ct):
    _, m = _run(config, ct, 300)
    return 1.0 - m.U_disk_mps[0] / config.site.u_inf


INDUCTION_CASE = dict(mesh={"Lx": 3000.0, "Ly": 2000.0, "Nx": 121, "Ny": 81}, x=[1000.0],
                      y=[1000.0], site={"lm_slope": 0.0}, turbines={"forcescale": 1.0})


@pytest.mark.parametrize("ct", [0.5, 1.0, 2.0])
def test_single_rotor_induction_against_momentum_theory(make_plant, ct, monkeypatch):
    """1-D momentum theory: C'_T = 4a/(1-a), i.e. a = C'_T/(4 + C'_T), with forcescale 1.

    Tolerance and why: WFSim's partial 3-D continuity (∂u/∂x + 2∂v/∂y = 0) lets the stream tube
    widen twice as easily as in 2-D, which lowers the induction to about 0.77 of the theory
    (WFSim's forcescale ≈ 1.9 compensates); we require 0.70–0.85. With plain 2-D continuity the
    same discretisation must reproduce the theory to within 10 % (measured 2–8 %, growing with
    C'_T: the force acts on one u node half a cell upstream of the disk centre, the upwind scheme
    diffuses the jump, and the 16 D wide domain adds a little blockage).
    """
    config = make_plant(**INDUCTION_CASE)
    theory = ct / (4.0 + ct)
    a = _induction(config, ct)
    assert 0.70 * theory <= a <= 0.85 * theory
    monkeypatch.setattr(pressure, "CONTINUITY_V_FACTOR", 1.0)
    a_2d = _induction(config, ct)
    assert a_2d == pytest.approx(theory, rel=0.10)


def test_wake_deficit_recovers_downstream(make_plant):
    config = make_plant(mesh={"Lx": 3000.0, "Ly": 1200.0, "Nx": 121, "Ny": 41}, x=[400.0],
                        y=[600.0])
    farm, _ = _run(config, 2.0, 500)  # the wake crosses the domain in ~300 s
    g, D = farm.grid, config.turbines.diameter
    centre = int(np.argmin(np.abs(g.y_u - 600.0)))
    deficit = 1.0 - farm.flow.u[:, centre] / config.site.u_inf
    x_rel = g.x_u - 400.0
    behind = x_rel > 0
    peak_at_D = x_rel[behind][int(np.argmax(deficit[behind]))] / D
    peak = float(deficit[behind].max())
    at = {k: deficit[int(np.argmin(np.abs(x_rel - k * D)))] for k in (8, 12, 16, 20)}
    # the deficit builds in the near wake (pressure recovery), then mixing makes it recover
    assert 0.5 < peak < 1.0 and 0.0 < peak_at_D < 6.0
    assert peak > at[8] > at[12] > at[16] > at[20]
    assert at[20] < 0.6 * peak
    assert np.all(deficit[x_rel < -3 * D] < 0.05)  # upstream: only the induction zone


def test_symmetric_layout_gives_a_mirror_symmetric_flow(make_plant):
    # a rotor on the axis and a pair mirrored about y = Ly/2 = 600 m, oblique-free inflow
    config = make_plant(x=[500.0, 1200.0, 1200.0], y=[600.0, 300.0, 900.0])
    farm, m = _run(config, np.array([2.0, 1.5, 1.5]), 200)
    u, v = farm.flow.u, farm.flow.v
    scale = config.site.u_inf
    assert np.max(np.abs(u[:, 1:-1] - u[:, 1:-1][:, ::-1])) < 1e-9 * scale
    # v sits between rows: v[:, j] mirrors to -v[:, Ny - j]
    Ny = farm.grid.Ny
    inner = np.arange(2, Ny - 1)
    assert np.max(np.abs(v[:, inner] + v[:, Ny - inner])) < 1e-9 * scale
    assert m.power_W[1] == pytest.approx(m.power_W[2], rel=1e-10)
    assert np.max(np.abs(v)) > 1e-3  # the test is not vacuous: there is lateral flow
