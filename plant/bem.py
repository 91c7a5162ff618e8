"""Steady blade-element momentum (BEM) theory of an axial-flow rotor: C_P and C_T from (λ, β).

Pure numerics: geometry and polars come in as arrays (:mod:`plant.bem_tables` reads them from
files). For each annulus at radius r (element length Δr, chord c, twist θ_t, B blades, local
speed ratio λ_r = λ r / R, local solidity σ' = B c / (2π r)) the inflow angle φ solves the balance
of blade-element forces and annulus momentum (e.g. Hansen, *Aerodynamics of Wind Turbines*,
3rd ed. 2015, ch. 6; Manwell, McGowan & Rogers, *Wind Energy Explained*, 2nd ed. 2009, §3.8):

- angle of attack α = φ − (θ_t + β); polar C_l(α), C_d(α) of the station's airfoil;
- normal and tangential force coefficients C_n = C_l cos φ + C_d sin φ,
  C_t = C_l sin φ − C_d cos φ;
- Prandtl's tip and hub loss F = F_tip F_hub,
  F_tip = (2/π) arccos exp(−B (R − r) / (2 r |sin φ|)),
  F_hub = (2/π) arccos exp(−B (r − R_hub) / (2 R_hub |sin φ|));
- axial induction from the annulus balance, with k = σ' C_n / (4 F sin²φ): the momentum branch
  4 a F (1 − a) = 4 F k (1 − a)², i.e. a = k / (1 + k), for a ≤ 0.4, and above it Buhl's
  high-induction (turbulent-wake-state) thrust C_T,loc = 8/9 + (4F − 40/9) a + (50/9 − 4F) a²
  (M. L. Buhl, NREL/TP-500-36834, 2005; continuous with momentum theory at a = 0.4), equated
  to the element thrust 4 F k (1 − a)²: the root of
  (4Fk − 50/9 + 4F) a² + (40/9 − 4F − 8Fk) a + (4Fk − 8/9) = 0 in [0.4, 1);
- tangential induction a' = k' / (1 − k'), k' = σ' C_t / (4 F sin φ cos φ);
- the kinematic closure tan φ = (1 − a) / (λ_r (1 + a')), written as the residual
  R(φ) = sin φ / (1 − a) − cos φ (1 − k') / λ_r = 0, which stays finite everywhere in
  0 < φ ≤ π/2 (the form of Ning, Wind Energy 17, 2014, who shows a root lies in that bracket
  in the windmill state); it is solved by bisection on every annulus at once. Every annulus of
  the 5-MW's table (λ 1..25, β 0..40°) has its root there; an operating point with an annulus
  that has none (the propeller-brake state, φ < 0) is refused rather than guessed.

Rotor coefficients sum the elements (midpoint rule on the published element lengths):
C_T = Σ B c W̃² C_n Δr / (π R²), C_P = λ Σ B c W̃² C_t r Δr / (π R³), with the relative speed
W̃² = (1 − a)² + (λ_r (1 + a'))² per unit free-stream speed. Rigid, planar rotor in uniform
axial inflow: no precone, shaft tilt, shear or yaw; steady, 2-D polars as given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BUHL_INDUCTION = 0.4  # Buhl's correction takes over from momentum theory above this a
_PHI_EPS = 1e-6  # rad: the brackets stop short of φ = 0, where sin φ = 0
_BISECTIONS = 60  # halvings of a bracket of ≤ π/2: ~1e-18 rad, below double precision


@dataclass(frozen=True)
class Polar:
    """An airfoil's static polar: lift and drag coefficients against angle of attack.

    ``alpha_deg`` increasing, shape (M,), covering −180..180°; ``cl``, ``cd`` shape (M,)."""

    name: str
    alpha_deg: np.ndarray
    cl: np.ndarray
    cd: np.ndarray

    def __post_init__(self) -> None:
        a = np.asarray(self.alpha_deg)
        if a.ndim != 1 or a.size < 2 or np.any(np.diff(a) <= 0):
            raise ValueError(f"polar {self.name!r}: alpha_deg must increase strictly")
        if np.shape(self.cl) != a.shape or np.shape(self.cd) != a.shape:
            raise ValueError(f"polar {self.name!r}: cl and cd need one value per alpha")
        if a[0] > -180.0 + 1e-9 or a[-1] < 180.0 - 1e-9:
            raise ValueError(f"polar {self.name!r}: alpha_deg must span -180..180 deg, "
                             f"got {a[0]}..{a[-1]}")


@dataclass(frozen=True)
class Blade:
    """A rotor's blade elements, shapes (S,): centre radius ``r_m`` (from the rotor axis),
    length ``dr_m``, ``chord_m``, aerodynamic ``twist_deg``, and ``polar_index`` into
    ``polars``; ``hub_radius_m`` < every r < ``tip_radius_m``; ``blades`` B."""

    r_m: np.ndarray
    dr_m: np.ndarray
    chord_m: np.ndarray
    twist_deg: np.ndarray
    polar_index: np.ndarray
    polars: tuple[Polar, ...]
    hub_radius_m: float
    tip_radius_m: float
    blades: int

    def __post_init__(self) -> None:
        n = np.shape(self.r_m)
        for name in ("dr_m", "chord_m", "twist_deg", "polar_index"):
            if np.shape(getattr(self, name)) != n:
                raise ValueError(f"blade {name} needs one value per element ({n[0]})")
        r = np.asarray(self.r_m)
        if np.any(r <= self.hub_radius_m) or np.any(r >= self.tip_radius_m):
            raise ValueError(f"blade r_m must lie between hub_radius_m = {self.hub_radius_m} "
                             f"and tip_radius_m = {self.tip_radius_m}")
        idx = np.asarray(self.polar_index)
        if np.any(idx < 0) or np.any(idx >= len(self.polars)):
            raise ValueError(f"blade polar_index must lie in 0..{len(self.polars) - 1}")


def _prandtl(blade: Blade, r: np.ndarray, sin_phi: np.ndarray) -> np.ndarray:
    """Prandtl's combined tip and hub loss factor F ∈ (0, 1] (a floor keeps k finite)."""
    s = np.maximum(np.abs(sin_phi), 1e-9)
    B, R, Rh = blade.blades, blade.tip_radius_m, blade.hub_radius_m
    f_tip = (2.0 / math.pi) * np.arccos(np.exp(-B * (R - r) / (2.0 * r * s)))
    f_hub = (2.0 / math.pi) * np.arccos(np.exp(-B * (r - Rh) / (2.0 * Rh * s)))
    return np.maximum(f_tip * f_hub, 1e-6)


def _nonzero(x: np.ndarray, tiny: float = 1e-9) -> np.ndarray:
    """``x`` kept at least ``tiny`` away from 0, its sign kept (a divisor near a singularity)."""
    return np.where(np.abs(x) < tiny, np.copysign(tiny, x), x)


def axial_induction(k: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Axial induction a of an annulus from k = σ' C_n / (4 F sin²φ) and its loss factor F:
    momentum theory a = k / (1 + k) up to a = 0.4, Buhl's high-induction thrust above."""
    a_mom = k / _nonzero(1.0 + k, 1e-12)
    four_fk = 4.0 * F * k
    A = four_fk - 50.0 / 9.0 + 4.0 * F
    Bq = 40.0 / 9.0 - 4.0 * F - 2.0 * four_fk
    C = four_fk - 8.0 / 9.0
    disc = np.sqrt(np.maximum(Bq * Bq - 4.0 * A * C, 0.0))
    # the smaller root, in the cancellation-free form 2C / (−B + √disc)
    denom = -Bq + disc
    a_buhl = 2.0 * C / _nonzero(denom, 1e-12)
    high = k > BUHL_INDUCTION / (1.0 - BUHL_INDUCTION)  # a_mom > 0.4
    return np.where(high, a_buhl, a_mom)


@dataclass(frozen=True)
class _Annulus:
    """One evaluation of the annulus balance at inflow angles φ (all arrays broadcast)."""

    residual: np.ndarray
    a: np.ndarray
    a_prime: np.ndarray
    cn: np.ndarray
    ct: np.ndarray


def _cl_cd(blade: Blade, alpha_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each element's polar at its angle of attack; ``alpha_deg`` shape (..., S)."""
    alpha = (alpha_deg + 180.0) % 360.0 - 180.0  # wrap into the polars' −180..180°
    cl = np.empty_like(alpha)
    cd = np.empty_like(alpha)
    idx = np.asarray(blade.polar_index)
    for p, polar in enumerate(blade.polars):
        cols = np.nonzero(idx == p)[0]
        if cols.size:
            cl[..., cols] = np.interp(alpha[..., cols], polar.alpha_deg, polar.cl)
            cd[..., cols] = np.interp(alpha[..., cols], polar.alpha_deg, polar.cd)
    return cl, cd


def _annulus(blade: Blade, phi: np.ndarray, lam_r: np.ndarray, sigma: np.ndarray,
             theta_rad: np.ndarray) -> _Annulus:
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)
    cl, cd = _cl_cd(blade, np.degrees(phi - theta_rad))
    cn = cl * cos_phi + cd * sin_phi
    ct = cl * sin_phi - cd * cos_phi
    F = _prandtl(blade, np.asarray(blade.r_m), sin_phi)
    k = sigma * cn / (4.0 * F * sin_phi**2)
    kp = sigma * ct / (4.0 * F * sin_phi * cos_phi)
    a = axial_induction(k, F)
    residual = sin_phi / _nonzero(1.0 - a) - cos_phi * (1.0 - kp) / lam_r
    a_prime = kp / _nonzero(1.0 - kp)
    return _Annulus(residual, a, a_prime, cn, ct)


def _bisect(blade: Blade, lo: np.ndarray, hi: np.ndarray, lam_r: np.ndarray,
            sigma: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """φ in [lo, hi] with R(φ) = 0, where R(lo) and R(hi) differ in sign (elementwise)."""
    r_lo = _annulus(blade, lo, lam_r, sigma, theta).residual
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        r_mid = _annulus(blade, mid, lam_r, sigma, theta).residual
        left = np.sign(r_mid) == np.sign(r_lo)
        lo = np.where(left, mid, lo)
        r_lo = np.where(left, r_mid, r_lo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def rotor_coefficients(blade: Blade, tsr: np.ndarray,
                       pitch_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C_P, C_T) of the rotor at tip-speed ratios ``tsr`` (λ = ΩR/U, > 0) and blade pitches
    ``pitch_deg`` (β, positive to feather), broadcast together to one shape; dimensionless,
    referred to the free-stream speed U and the swept area π R² (see module doc)."""
    lam, beta = np.broadcast_arrays(np.asarray(tsr, dtype=float),
                                    np.asarray(pitch_deg, dtype=float))
    if np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError("tsr: tip-speed ratios must be finite and > 0")
    if np.any(~np.isfinite(beta)) or np.any(np.abs(beta) > 90.0):
        raise ValueError("pitch_deg: pitch must be finite and within -90..90 deg")
    shape = lam.shape
    r = np.asarray(blade.r_m, dtype=float)
    R = blade.tip_radius_m
    lam_r = lam.reshape(-1, 1) * r / R  # (K, S)
    sigma = np.broadcast_to(blade.blades * np.asarray(blade.chord_m) / (2.0 * math.pi * r),
                            lam_r.shape)
    theta = np.radians(np.asarray(blade.twist_deg)[None, :] + beta.reshape(-1, 1))
    theta = np.broadcast_to(theta, lam_r.shape)

    def res(phi: float) -> np.ndarray:
        return _annulus(blade, np.full(lam_r.shape, phi), lam_r, sigma, theta).residual

    windmill = np.sign(res(_PHI_EPS)) != np.sign(res(math.pi / 2))
    if not np.all(windmill):
        k = int(np.nonzero(~windmill.all(axis=1))[0][0])
        raise ValueError(f"tsr = {lam.reshape(-1)[k]:g}, pitch_deg = {beta.reshape(-1)[k]:g}: "
                         "an annulus has no windmill-state solution (0 < phi <= 90 deg); the "
                         "propeller-brake state is outside this solver")
    lo = np.full(lam_r.shape, _PHI_EPS)
    hi = np.full(lam_r.shape, math.pi / 2)
    phi = _bisect(blade, lo, hi, lam_r, sigma, theta)
    sol = _annulus(blade, phi, lam_r, sigma, theta)
    w2 = (1.0 - sol.a) ** 2 + (lam_r * (1.0 + sol.a_prime)) ** 2
    bc_dr = blade.blades * np.asarray(blade.chord_m) * np.asarray(blade.dr_m)
    ct = np.sum(bc_dr * w2 * sol.cn, axis=1) / (math.pi * R**2)
    cp = lam.reshape(-1) * np.sum(bc_dr * w2 * sol.ct * r, axis=1) / (math.pi * R**3)
    return cp.reshape(shape), ct.reshape(shape)


def induction_from_thrust(ct: np.ndarray) -> np.ndarray:
    """Rotor-averaged axial induction a of a thrust coefficient C_T (dimensionless) under the
    same momentum relation as the annuli, without losses (F = 1): C_T = 4a(1 − a) up to
    C_T = 0.96 (a = 0.4), Buhl's C_T = 8/9 − 4a/9 + 14a²/9 above, up to C_T = 2 (a = 1;
    larger values are held there). Negative C_T (a propelling rotor) gives a < 0."""
    ct = np.minimum(np.asarray(ct, dtype=float), 2.0)
    t_switch = 4.0 * BUHL_INDUCTION * (1.0 - BUHL_INDUCTION)
    a_mom = 0.5 * (1.0 - np.sqrt(np.maximum(1.0 - ct, 0.0)))
    a_buhl = (4.0 / 9.0 + np.sqrt(np.maximum(16.0 / 81.0 - 56.0 / 9.0 * (8.0 / 9.0 - ct),
                                             0.0))) / (28.0 / 9.0)
    return np.where(ct <= t_switch, a_mom, a_buhl)
