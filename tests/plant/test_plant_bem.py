"""Our blade-element momentum solver (plant.bem) and the NREL 5-MW tables computed with it,
against the 5-MW's published numbers (Jonkman et al. 2009, NREL/TP-500-38060) and theory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.bem import (
    BUHL_INDUCTION,
    Blade,
    Polar,
    axial_induction,
    induction_from_thrust,
    rotor_coefficients,
)
from plant.bem_tables import TABLE_PATH, compute_tables, load_tables, read_blade

RPM = 2 * math.pi / 60
RHO = 1.225  # Jonkman et al. 2009 use sea-level air
AREA_M2 = math.pi * 63.0**2


@pytest.fixture(scope="module")
def blade() -> Blade:
    return read_blade()


def test_peak_power_coefficient_is_the_5mw_rotors(blade: Blade) -> None:
    """Jonkman et al. 2009 §7.3: peak C_P 0.482 at λ = 7.55, β = 0 (WT_Perf; our rotor is
    planar, without its 2.5° precone and 5° tilt, and comes out 2 % higher)."""
    lam = np.linspace(6.0, 9.5, 141)
    cp, _ = rotor_coefficients(blade, lam, np.zeros_like(lam))
    assert 0.48 <= cp.max() <= 0.495
    assert 7.4 <= lam[np.argmax(cp)] <= 8.0
    # pitching away from the optimum only loses power
    cp_pitched, _ = rotor_coefficients(blade, np.full(4, 7.55), np.array([2.0, 5.0, 10.0, 20.0]))
    assert np.all(np.diff(np.concatenate([[cp.max()], cp_pitched])) < 0)


def test_thrust_at_rated_wind_is_about_0_8_mn(blade: Blade) -> None:
    """At rated wind (11.4 m/s, 12.1 rpm: λ = 7.0, β = 0) the 5-MW's rotor thrust is its
    largest, about 0.8 MN (Jonkman et al. 2009 Fig. 9-1), C_T ≈ 0.75–0.8."""
    lam = 12.1 * RPM * 63.0 / 11.4
    cp, ct = rotor_coefficients(blade, np.array([lam]), np.zeros(1))
    thrust_N = 0.5 * RHO * AREA_M2 * 11.4**2 * ct[0]
    assert 0.73 <= ct[0] <= 0.82
    assert 0.72e6 <= thrust_N <= 0.82e6
    # and the aerodynamic power there covers rated electrical power (5 MW / 94.4 %)
    assert 0.5 * RHO * AREA_M2 * 11.4**3 * cp[0] >= 5e6 / 0.944


@pytest.mark.parametrize(("wind_mps", "pitch_deg"), [
    (13.0, 6.60), (14.0, 8.70), (16.0, 12.06), (18.0, 14.92), (20.0, 17.47), (22.0, 19.94),
    (25.0, 23.47)])
def test_rated_power_pitch_matches_the_5mw_report(blade: Blade, wind_mps: float,
                                                  pitch_deg: float) -> None:
    """Jonkman et al. 2009 Table 7-1: the blade pitch that holds rated power (5 MW / 94.4 %
    aerodynamic) at rated speed (12.1 rpm) in region 3. Our table's pitch is within 0.5°."""
    lam = 12.1 * RPM * 63.0 / wind_mps
    cp_needed = 5e6 / 0.944 / (0.5 * RHO * AREA_M2 * wind_mps**3)
    betas = np.linspace(pitch_deg - 3.0, pitch_deg + 3.0, 601)
    cp, _ = rotor_coefficients(blade, np.full_like(betas, lam), betas)
    assert np.all(np.diff(cp) < 0)  # one crossing in the window
    assert np.interp(-cp_needed, -cp, betas) == pytest.approx(pitch_deg, abs=0.5)


def test_committed_table_is_what_the_solver_gives_from_the_committed_data(blade: Blade) -> None:
    """The table in the package must be reproducible from the blade and polars beside it
    (regenerate with ``python -m plant.bem_generate``)."""
    tsr, pitch, cp, ct = load_tables(TABLE_PATH)
    cp_now, ct_now = compute_tables(blade)
    np.testing.assert_allclose(cp, cp_now, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ct, ct_now, rtol=1e-9, atol=1e-12)
    assert tsr[0] <= 1.0 and tsr[-1] >= 25.0 and pitch[0] == 0.0 and pitch[-1] >= 40.0


def test_annulus_solution_satisfies_momentum_and_blade_element_balance(blade: Blade) -> None:
    """A one-element rotor (the 5-MW's element at r = 44.55 m alone) solved by the BEM must
    give the thrust of a hand balance of the same element: a and a' from the momentum branch
    a = k/(1 + k), a' = k'/(1 − k'), φ where the velocity triangle
    tan φ = (1 − a)/(λ_r (1 + a')) closes, found by a scan instead of the solver's bisection."""
    i = 11
    one = Blade(r_m=blade.r_m[i:i + 1], dr_m=blade.dr_m[i:i + 1],
                chord_m=blade.chord_m[i:i + 1], twist_deg=blade.twist_deg[i:i + 1],
                polar_index=np.zeros(1, dtype=int),
                polars=(blade.polars[int(blade.polar_index[i])],),
                hub_radius_m=blade.hub_radius_m, tip_radius_m=blade.tip_radius_m, blades=3)
    lam = 7.0
    _, ct = rotor_coefficients(one, np.array([lam]), np.zeros(1))
    r, c = one.r_m[0], one.chord_m[0]
    lam_r, sigma = lam * r / 63.0, 3 * c / (2 * math.pi * r)
    polar = one.polars[0]

    def balance(phi: float) -> tuple[float, float, float]:
        alpha = math.degrees(phi) - one.twist_deg[0]
        cl = np.interp(alpha, polar.alpha_deg, polar.cl)
        cd = np.interp(alpha, polar.alpha_deg, polar.cd)
        cn = cl * math.cos(phi) + cd * math.sin(phi)
        ctan = cl * math.sin(phi) - cd * math.cos(phi)
        f = 3 * (63.0 - r) / (2 * r * math.sin(phi))
        fh = 3 * (r - 1.5) / (2 * 1.5 * math.sin(phi))
        F = (2 / math.pi) ** 2 * math.acos(math.exp(-f)) * math.acos(math.exp(-fh))
        a = 1.0 / (4 * F * math.sin(phi) ** 2 / (sigma * cn) + 1.0)  # momentum branch
        ap = 1.0 / (4 * F * math.sin(phi) * math.cos(phi) / (sigma * ctan) - 1.0)
        return a, ap, cn

    # the velocity triangle closes at one φ; find it by a fine scan (independent of bisection)
    phis = np.radians(np.linspace(3.0, 20.0, 17001))  # 0.001° apart
    gaps = []
    for phi in phis:
        a, ap, _ = balance(float(phi))
        gaps.append(math.tan(phi) - (1 - a) / (lam_r * (1 + ap)))
    phi = float(phis[int(np.argmin(np.abs(gaps)))])
    a, ap, cn = balance(phi)
    assert a < BUHL_INDUCTION  # this element is in the momentum branch
    w2 = (1 - a) ** 2 + (lam_r * (1 + ap)) ** 2
    ct_hand = 3 * c * w2 * cn * one.dr_m[0] / (math.pi * 63.0**2)
    assert ct[0] == pytest.approx(ct_hand, rel=2e-3)


def test_high_induction_branch_is_buhls_and_continuous() -> None:
    """a(k, F) from the annulus balance: momentum theory up to a = 0.4, Buhl's thrust above,
    continuous at the switch; the Buhl root satisfies 4Fk(1 − a)² = C_T,Buhl(a)."""
    F = np.array([1.0, 0.8, 0.5])
    k_switch = 0.4 / 0.6
    below = axial_induction(np.full(3, k_switch - 1e-9), F)
    above = axial_induction(np.full(3, k_switch + 1e-9), F)
    np.testing.assert_allclose(below, 0.4, atol=1e-8)
    np.testing.assert_allclose(above, 0.4, atol=1e-6)
    k = np.array([1.0, 2.0, 5.0])
    a = axial_induction(k, F)
    assert np.all((a > 0.4) & (a < 1.0))
    buhl = 8 / 9 + (4 * F - 40 / 9) * a + (50 / 9 - 4 * F) * a**2
    np.testing.assert_allclose(4 * F * k * (1 - a) ** 2, buhl, rtol=1e-10)


def test_induction_from_thrust_inverts_the_momentum_relation() -> None:
    a = np.array([-0.05, 0.1, 0.25, 0.39, 0.45, 0.6, 0.9])
    ct = np.where(a <= 0.4, 4 * a * (1 - a), 8 / 9 - 4 * a / 9 + 14 * a**2 / 9)
    np.testing.assert_allclose(induction_from_thrust(ct), a, atol=1e-12)


def test_bad_input_is_refused_with_the_field_named(blade: Blade) -> None:
    with pytest.raises(ValueError, match="tsr"):
        rotor_coefficients(blade, np.array([0.0]), np.zeros(1))
    with pytest.raises(ValueError, match="pitch_deg"):
        rotor_coefficients(blade, np.array([7.0]), np.array([95.0]))
    with pytest.raises(ValueError, match="alpha_deg must increase"):
        Polar("bad", np.array([-180.0, 0.0, 0.0, 180.0]), np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="polar_index"):
        Blade(r_m=blade.r_m, dr_m=blade.dr_m, chord_m=blade.chord_m, twist_deg=blade.twist_deg,
              polar_index=blade.polar_index + 8, polars=blade.polars,
              hub_radius_m=1.5, tip_radius_m=63.0, blades=3)
