"""The paper's turbine (its Fig. 2): a single-mass rotor with torque and pitch control.

Per turbine, integrated in ``substeps`` steps over each plant step h with the rotor's disk speed
U_d (from the flow, held over the step):

- aerodynamics from (λ', β) tables, λ' = ω R / U_d the tip-speed ratio on the disk speed:
  ``P_aero = κ_P C'_P U_d³``, thrust coefficient ``C'_T`` for the flow's actuator force and the
  reported thrust (κ_P = powerscale ½ρA, as the lag-only turbine; see :func:`disk_tables`);
- drive train, one mass: ``J_eq dω/dt = P_aero/ω − n T_g``, ``J_eq = J_rotor + n² J_gen``;
- torque (the converter, first-order lag τ_c): ``T_g* = min(P*/(η ω_g), K ω_g²)`` — the
  central command P*, capped by the MPPT torque law (the paper's switch SW: a turbine asked for
  more than it can give runs at its best tip-speed ratio instead of stalling);
- pitch: a gain-scheduled PI speed controller on the generator-speed error against the rated
  speed, rate-limited, in [0, 90]°: with T_g following P*, a surplus of aerodynamic power
  accelerates the rotor until the pitch loop holds it at rated speed and sheds the surplus, so
  the turbine tracks P* below as above rated wind, and never exceeds its speed or power rating.

The paper puts the speed PI on the generator torque and leaves the pitch loop to the limits; we
follow the NREL 5-MW baseline controller's arrangement instead (torque: power law, pitch: speed
PI; Jonkman et al. 2009 §7), which tracks P* with the same blocks and needs no speed reference
computed from an unknown free-stream speed.

Aerodynamic tables: C_P(λ, β) is Heier's analytic fit (S. Heier, Grid Integration of Wind
Energy Conversion Systems, Wiley 1998; the fit of MATLAB's wind-turbine block),
``C_P = c1 (c2/λ_i − c3 β − c4) e^(−c5/λ_i) + c6 λ``,
``1/λ_i = 1/(λ + 0.08 β) − 0.035/(β³ + 1)``, (c1..c6) = (0.5176, 116, 0.4, 5, 21, 0.0068),
rescaled to the NREL 5-MW rotor's peak C_P = 0.482 at λ = 7.55, β = 0 (Jonkman et al. 2009
§7.3): ``C_P^5MW(λ, β) = (0.482 / C_P,max) C_P^Heier(λ · λ*_Heier / 7.55, β)``. The induction a
follows from momentum theory, ``C_P = 4a(1 − a)²`` on the branch a ≤ 1/3, then
``C_T = 4a(1 − a)``, ``C'_T = C_T/(1 − a)² = 4a/(1 − a)``, ``C'_P = C_P/(1 − a)³``, and the
disk tip-speed ratio ``λ' = λ/(1 − a)``; the tables are resampled on a uniform λ' grid.

Momentum theory makes C'_P = C'_T, which is what the WFSim actuator disk (P = κ_P C'_T U_d³,
F = κ_F C'_T U_d²) and the farm QP assume, so the rotor stays consistent with the flow model and
the controller's model; the rotor's losses appear as less induction instead: its greedy C'_T is
≈ 0.87 (a = 0.18 at C_P = 0.482), not WFSim's 2 (a = 1/3, Betz). The QP's upper C'_T bound is
limited to that value for a rotor plant (:func:`greedy_ct_prime`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator
from scipy.optimize import brentq

from wfdmpc.config.rotor import RotorConfig

HEIER = (0.5176, 116.0, 0.4, 5.0, 21.0, 0.0068)
NREL5MW_CP_MAX = 0.482  # Jonkman et al. 2009 §7.3
NREL5MW_TSR_OPT = 7.55
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
REGION_25_SLIP = 0.1  # NREL 5-MW region 2½: generator slip of the torque line (Jonkman §7.4)
BETA_GRID_DEG = np.linspace(0.0, 40.0, 81)
TSR_DISK_GRID = np.linspace(0.5, 30.0, 296)


def heier_cp(tsr: np.ndarray, beta_deg: np.ndarray) -> np.ndarray:
    """Heier's C_P(λ, β) fit (dimensionless, negative values clipped to 0)."""
    c1, c2, c3, c4, c5, c6 = HEIER
    lam = np.maximum(tsr, 1e-3)
    inv = 1.0 / (lam + 0.08 * beta_deg) - 0.035 / (beta_deg**3 + 1.0)
    return np.maximum(c1 * (c2 * inv - c3 * beta_deg - c4) * np.exp(-c5 * inv) + c6 * lam, 0.0)


def _heier_optimum() -> tuple[float, float]:
    lam = np.linspace(2.0, 14.0, 12001)
    cp = heier_cp(lam, np.zeros_like(lam))
    k = int(np.argmax(cp))
    return float(lam[k]), float(cp[k])


def nrel5mw_cp(tsr: np.ndarray, beta_deg: np.ndarray) -> np.ndarray:
    """C_P(λ, β) of the NREL 5-MW rotor: Heier's fit moved to its peak (see module doc)."""
    lam_opt, cp_max = _heier_optimum()
    return NREL5MW_CP_MAX / cp_max * heier_cp(tsr * lam_opt / NREL5MW_TSR_OPT, beta_deg)


def induction(cp: np.ndarray) -> np.ndarray:
    """Axial induction a ∈ [0, 1/3] with 4a(1 − a)² = C_P (momentum theory)."""
    cp = np.clip(cp, 0.0, 16.0 / 27.0 - 1e-12)
    out = np.empty_like(cp)
    for k, c in np.ndenumerate(cp):
        out[k] = 0.0 if c <= 0 else brentq(lambda a, c=c: 4 * a * (1 - a) ** 2 - c, 0.0, 1 / 3)
    return out


@functools.cache
def disk_tables() -> tuple[RegularGridInterpolator, RegularGridInterpolator]:
    """(C'_P, C'_T) as functions of (λ', β in deg) on the disk tip-speed ratio (see doc)."""
    tsr = np.linspace(0.05, 20.0, 400)
    cpp = np.zeros((TSR_DISK_GRID.size, BETA_GRID_DEG.size))
    ctp = np.zeros_like(cpp)
    for j, beta in enumerate(BETA_GRID_DEG):
        cp = nrel5mw_cp(tsr, np.full_like(tsr, beta))
        a = induction(cp)
        tsr_disk = tsr / (1.0 - a)  # increasing in λ on this branch
        order = np.argsort(tsr_disk)
        cpp[:, j] = np.interp(TSR_DISK_GRID, tsr_disk[order], (cp / (1 - a) ** 3)[order],
                              right=0.0)
        ctp[:, j] = np.interp(TSR_DISK_GRID, tsr_disk[order], (4 * a / (1 - a))[order],
                              right=0.0)
    grid = (TSR_DISK_GRID, BETA_GRID_DEG)
    return (RegularGridInterpolator(grid, cpp, bounds_error=False, fill_value=None),
            RegularGridInterpolator(grid, ctp, bounds_error=False, fill_value=None))


@functools.cache
def greedy_ct_prime() -> float:
    """The largest C'_T (= C'_P, momentum theory) of the rotor at zero pitch: its greedy, best
    tip-speed-ratio operating point (≈ 0.87; the lag-only turbine's greedy C'_T is 2)."""
    lam = np.linspace(2.0, 14.0, 1201)
    a = induction(nrel5mw_cp(lam, np.zeros_like(lam)))
    return float(np.max(4 * a / (1 - a)))


class RotorTurbines:
    """All turbines' rotor, torque and pitch states (shapes (N,)); see module doc.

    ``kappa_P`` (W/(m/s)³) as the lag-only turbine's; ``radius_m`` the rotor radius;
    ``rated_power_W`` the electrical rating (0: no cap on the torque command).
    """

    def __init__(self, cfg: RotorConfig, n: int, kappa_P: float, radius_m: float,
                 rated_power_W: float, h_s: float) -> None:
        self.cfg, self.n, self.kappa_P, self.R = cfg, n, kappa_P, radius_m
        self.rated_power_W = rated_power_W
        self.dt_s = h_s / cfg.substeps
        self.J = cfg.rotor_inertia_kgm2 + cfg.gearbox_ratio**2 * cfg.generator_inertia_kgm2
        self.w_rated = cfg.rated_rotor_speed_rpm * RPM
        self.w_min = cfg.min_rotor_speed_rpm * RPM
        self.K_opt = cfg.optimal_torque_Nm_per_rpm2 / RPM**2  # N m/(rad/s)² on the HSS
        self.cpp, self.ctp = disk_tables()
        self.omega = np.full(n, self.w_rated)  # rotor speed (rad/s)
        self.torque_Nm = np.zeros(n)  # generator torque on the high-speed shaft (N m)
        self.beta_deg = np.zeros(n)
        self.pitch_int = np.zeros(n)  # integral of the generator-speed error (rad)

    def coefficients(self, U_disk_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C'_P, C'_T) now at disk speeds ``U_disk_mps``."""
        pts = np.column_stack([self.omega * self.R / np.maximum(U_disk_mps, 0.1), self.beta_deg])
        return np.maximum(self.cpp(pts), 0.0), np.maximum(self.ctp(pts), 0.0)

    def step(self, power_setpoint_W: np.ndarray,
             U_disk_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance h with setpoints P* (W) at disk speeds U_d (m/s); the step's mean electrical
        power (W) and mean C'_T, shapes (N,)."""
        c = self.cfg
        n_g = c.gearbox_ratio
        U3 = np.maximum(U_disk_mps, 0.0) ** 3
        p_sum, ct_sum = np.zeros(self.n), np.zeros(self.n)
        for _ in range(c.substeps):
            cp, ct = self.coefficients(U_disk_mps)
            w = np.maximum(self.omega, 0.05 * self.w_rated)
            w_g = n_g * w
            t_cmd = np.minimum(power_setpoint_W / (c.generator_efficiency * w_g),
                               self._mppt_torque(w_g))
            if self.rated_power_W > 0:
                t_cmd = np.minimum(t_cmd, self.rated_power_W / (c.generator_efficiency * w_g))
            t_cmd = np.where(self.omega <= self.w_min, 0.0, t_cmd)  # below its range: let it go
            self.torque_Nm += self.dt_s / c.converter_tau_s * (t_cmd - self.torque_Nm)
            aero_Nm = self.kappa_P * cp * U3 / w
            self.omega = np.maximum(
                self.omega + self.dt_s * (aero_Nm - n_g * self.torque_Nm) / self.J, 0.0)
            self._pitch(n_g * (self.omega - self.w_rated))
            p_sum += c.generator_efficiency * self.torque_Nm * n_g * self.omega
            ct_sum += ct
        return p_sum / c.substeps, ct_sum / c.substeps

    def _mppt_torque(self, w_g: np.ndarray) -> np.ndarray:
        """The greedy torque law (N m, HSS): K ω_g² (region 2), then NREL's region 2½, a line
        of 10 % slip up to rated torque at rated speed (Jonkman et al. 2009 §7.4)."""
        c = self.cfg
        w_rated_g = c.gearbox_ratio * self.w_rated
        region2 = self.K_opt * w_g**2
        if self.rated_power_W <= 0:
            return region2
        t_rated = self.rated_power_W / (c.generator_efficiency * w_rated_g)
        w_sync = w_rated_g / (1.0 + REGION_25_SLIP)
        line = t_rated * (w_g - w_sync) / (w_rated_g - w_sync)
        return np.minimum(np.maximum(region2, line), t_rated)

    def _pitch(self, err_g: np.ndarray) -> None:
        """Gain-scheduled PI on the generator-speed error (rad/s), rate- and range-limited."""
        c = self.cfg
        gk = 1.0 / (1.0 + self.beta_deg / c.pitch_schedule_deg)
        self.pitch_int += self.dt_s * err_g
        # anti-windup: the integral never asks for pitch outside [0, 90]°
        hi = math.radians(90.0) / max(c.pitch_ki, 1e-12)
        self.pitch_int = np.clip(self.pitch_int, 0.0, hi / np.maximum(gk, 1e-6))
        cmd = np.degrees(gk * (c.pitch_kp_s * err_g + c.pitch_ki * self.pitch_int))
        rate = c.pitch_rate_deg_per_s * self.dt_s
        self.beta_deg = np.clip(np.clip(cmd, self.beta_deg - rate, self.beta_deg + rate),
                                0.0, 90.0)

    def state(self) -> dict[str, np.ndarray]:
        return {"rotor_omega": self.omega.copy(), "rotor_torque": self.torque_Nm.copy(),
                "rotor_beta": self.beta_deg.copy(), "rotor_pitch_int": self.pitch_int.copy()}

    def set_state(self, snap: dict[str, np.ndarray]) -> None:
        for key in ("rotor_omega", "rotor_torque", "rotor_beta", "rotor_pitch_int"):
            if np.shape(snap[key]) != (self.n,):
                raise ValueError(f"snapshot {key!r} does not have {self.n} entries")
        self.omega = np.array(snap["rotor_omega"], dtype=float)
        self.torque_Nm = np.array(snap["rotor_torque"], dtype=float)
        self.beta_deg = np.array(snap["rotor_beta"], dtype=float)
        self.pitch_int = np.array(snap["rotor_pitch_int"], dtype=float)
