"""The paper's turbine (its Fig. 2): a single-mass rotor with torque and pitch control.

Per turbine, integrated in ``substeps`` steps over each plant step h with the rotor's disk speed
U_d (from the flow, held over the step):

- aerodynamics from (λ', β) tables, λ' = ω R / U_d the tip-speed ratio on the disk speed:
  ``P_aero = κ_P C'_P U_d³``, thrust coefficient ``C'_T`` for the flow's actuator force and the
  reported thrust (κ_P = powerscale ½ρA, as the lag-only turbine; see :func:`disk_tables`);
- drive train, one mass: ``J_eq dω/dt = P_aero/ω − n T_g``, ``J_eq = J_rotor + n² J_gen``;
- power reference: the central command P*, limited to the turbine's range at its own disk
  speed, ``η κ_P U_d³ [C'_T,min, C'_T,greedy]``, and the rating (as the lag turbine clips its
  C'_T command), then through the first-order lag τ the farm controller's model has
  (``turbines.tau_s``): the turbine responds to P* as the model's ĉ does;
- torque (the converter, first-order lag τ_c): ``T_g* = min(P_ref/(η ω_g), K ω_g²)`` — capped
  by the MPPT torque law with NREL's regions 1½ and 2½ (the paper's switch SW: a turbine asked
  for more than it can give runs at its best tip-speed ratio instead of stalling);
- pitch: a gain-scheduled PI speed controller on the generator-speed error against a speed
  reference — 5 % above the torque law's greedy speed in the (lagged) disk wind, at most rated
  speed — on top of a feedforward pitch from the C'_P table, the pitch at which the rotor's
  aerodynamic power is P_ref/η at its present tip-speed ratio; rate-limited, in [0, 90]°. A
  derated turbine sheds the surplus by pitch near its greedy speed (as derated turbines do), so
  its thrust follows its power within τ; above rated wind the PI holds rated speed.

Why (issue 11, diagnosed on the 64-turbine farm and a 3 × 8 farm at 9 m/s): the first version
held P* through the torque at once and shed surplus power only by letting the rotor run up to
rated speed (≈ 20 MJ of rotor kinetic energy: tens of seconds), so power jumped to P* while
C'_T, hence thrust, followed tens of seconds later. The farm's Kalman filters, whose model is
P = κ_P ĉ U³ and F = κ_F ĉ U² with ĉ lagging the command by τ, then read the mismatch as
wind-speed changes; their estimates ran off (to 0, negative, or tens of m/s), and the
controller's setpoints P* = κ_P Û³ c followed them. A setpoint of 0 (Û = 0) idled the rotor
with zero torque and, at the tip-speed ratio it ran up to, zero C'_T: zero power and zero
thrust, readings that agree with Û = 0 whatever U is — each turbine that got there stayed
there (the farm made 9 of 65 MW). Below the lowest rotor speed the torque was switched off
outright (a bang-bang limit cycle), now region 1½'s ramp.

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
# NREL 5-MW region 1½: the torque rises linearly from 0 at the lowest generator speed (670 rpm) to
# the region-2 law at 871 rpm, 30 % above it (Jonkman et al. 2009 §7.4)
REGION_15_SPAN = 0.3
# The pitch loop's speed reference below rated: this far above the torque law's greedy speed, so
# that turbulence around a greedy turbine does not pitch it (U_d changes by ~3 % per step)
PITCH_SPEED_MARGIN = 0.05
# Bump when the rotor model's results change: snapshots of another version (spin-up and warm-up
# caches) are refused on restore and rebuilt. 4: region 1½ torque ramp, setpoint limited to
# [C'_T,min, greedy], power reference lagged by τ, pitch speed reference below rated, pitch
# feedforward; 6: ct_command is the C'_T of the limited setpoint (1: the first release,
# snapshots without a version)
ROTOR_MODEL_VERSION = 6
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


def mppt_tsr_disk(kappa_P: float, radius_m: float, K_opt: float, gearbox_ratio: float) -> float:
    """The disk tip-speed ratio λ' at which the torque law K ω_g² (K in N m/(rad/s)², high-speed
    shaft) balances the aerodynamic torque at zero pitch: κ_P C'_P(λ') R³ = K n³ λ'³ (the
    torque law's greedy operating point; past the C'_P peak, where it is stable)."""
    cpp, _ = disk_tables()
    lam = np.linspace(2.0, 25.0, 4601)
    f = kappa_P * cpp(np.column_stack([lam, np.zeros_like(lam)])) * radius_m**3 \
        - K_opt * gearbox_ratio**3 * lam**3
    above = np.nonzero(f >= 0)[0]
    if above.size == 0:
        raise ValueError("optimal_torque_Nm_per_rpm2 is too large for this rotor: its torque "
                         "law stalls the rotor at every tip-speed ratio")
    return float(lam[above[-1]])


class RotorTurbines:
    """All turbines' rotor, torque and pitch states (shapes (N,)); see module doc.

    ``kappa_P`` (W/(m/s)³) as the lag-only turbine's; ``radius_m`` the rotor radius;
    ``rated_power_W`` the electrical rating (0: no cap on the torque command).
    """

    def __init__(self, cfg: RotorConfig, n: int, kappa_P: float, radius_m: float,
                 rated_power_W: float, h_s: float, ct_min: float = 0.0,
                 lag_a: float = 0.0) -> None:
        self.cfg, self.n, self.kappa_P, self.R = cfg, n, kappa_P, radius_m
        self.ct_min, self.lag_a = ct_min, lag_a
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
        self.tsr_mppt = mppt_tsr_disk(kappa_P, radius_m, self.K_opt, cfg.gearbox_ratio)
        self.power_ref_W = np.full(n, np.nan)  # the torque loop's lagged power reference (W)
        self.U_ref_mps = np.full(n, np.nan)  # lagged disk speed of the pitch speed reference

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
        # the turbine's response time: its power reference, and the wind speed its speed
        # reference is set from, follow through the lag the controller's model has (τ)
        p_cmd = self.power_command_W(power_setpoint_W, U_disk_mps)
        a = self.lag_a
        self.power_ref_W = np.where(np.isnan(self.power_ref_W), p_cmd,
                                    a * self.power_ref_W + (1 - a) * p_cmd)
        self.U_ref_mps = np.where(np.isnan(self.U_ref_mps), U_disk_mps,
                                  a * self.U_ref_mps + (1 - a) * U_disk_mps)
        w_ref = self.speed_reference(self.U_ref_mps)
        beta_ff = self.pitch_feedforward_deg(
            self.power_ref_W / (c.generator_efficiency * self.kappa_P * np.maximum(U3, 1e-3)),
            U_disk_mps)
        p_sum, ct_sum = np.zeros(self.n), np.zeros(self.n)
        for _ in range(c.substeps):
            cp, ct = self.coefficients(U_disk_mps)
            w = np.maximum(self.omega, 0.05 * self.w_rated)
            w_g = n_g * w
            t_cmd = np.minimum(self.power_ref_W / (c.generator_efficiency * w_g),
                               self._mppt_torque(w_g))
            self.torque_Nm += self.dt_s / c.converter_tau_s * (t_cmd - self.torque_Nm)
            aero_Nm = self.kappa_P * cp * U3 / w
            self.omega = np.maximum(
                self.omega + self.dt_s * (aero_Nm - n_g * self.torque_Nm) / self.J, 0.0)
            self._pitch(n_g * (self.omega - w_ref), beta_ff)
            p_sum += c.generator_efficiency * self.torque_Nm * n_g * self.omega
            ct_sum += ct
        return p_sum / c.substeps, ct_sum / c.substeps

    def speed_reference(self, U_disk_mps: np.ndarray) -> np.ndarray:
        """The pitch loop's rotor speed reference (rad/s), shape (N,): a margin above the
        speed the torque law settles at in wind U_d, in [1.3 ω_min, ω_rated]. A turbine
        given less than it can produce sheds the surplus by pitch at about its greedy speed,
        as a real derated turbine does, instead of running its rotor up to rated speed: the
        rotor's kinetic energy (≈ 20 MJ) would otherwise take tens of seconds to change and its
        thrust would follow the setpoint that slowly, not with the response time τ the farm
        controller's model has; with no surplus the rotor runs below the reference and the
        pitch stays at 0."""
        w_greedy = (1.0 + PITCH_SPEED_MARGIN) * self.tsr_mppt * U_disk_mps / self.R
        return np.clip(w_greedy, (1.0 + REGION_15_SPAN) * self.w_min, self.w_rated)

    def ct_command(self, power_setpoint_W: np.ndarray, U_disk_mps: np.ndarray) -> np.ndarray:
        """The command in force, in the farm controller's terms: the C'_T its turbine model
        (P = κ_P C'_T U³, as the lag turbine's ``ct_from_power``) gives the limited setpoint,
        ``P/(κ_P U_d³)``, shape (N,). The rotor steers to C'_T = P/(η κ_P U_d³); reporting
        that instead (tried) lets the filters' process input disagree with the QP's own c by
        η, and the 64-turbine run tracked worse (RMS 7.3 against 4.1 MW, 120 s)."""
        return self.power_command_W(power_setpoint_W, U_disk_mps) \
            / (self.kappa_P * np.maximum(U_disk_mps, 1e-3) ** 3)

    def power_command_W(self, power_setpoint_W: np.ndarray,
                        U_disk_mps: np.ndarray) -> np.ndarray:
        """The electrical power (W) the torque loop is given for setpoints P* (W), shape (N,):
        P* limited to the turbine's C'_T range (C'_T,min to its greedy C'_T) and rating, as the
        lag turbine limits its C'_T command (:func:`plant.actuator.ct_from_power`, with its own
        disk speed U_d). The floor
        ``η κ_P C'_T,min U_d³`` is the electrical power of the rotor held at C'_T,min
        (momentum theory: C'_P = C'_T); without it a setpoint of 0 idles the rotor with no
        torque and, at the high tip-speed ratio it runs up to, no thrust either — readings of
        zero power and zero thrust, from which no filter can tell the wind speed, so the
        controller's P* = κ_P Û³ c stays 0 whatever c: the farm locks itself out."""
        eta_U3 = self.cfg.generator_efficiency * self.kappa_P * np.maximum(U_disk_mps, 0.0) ** 3
        p = np.clip(power_setpoint_W, eta_U3 * self.ct_min, eta_U3 * greedy_ct_prime())
        return np.minimum(p, self.rated_power_W) if self.rated_power_W > 0 else p

    def _mppt_torque(self, w_g: np.ndarray) -> np.ndarray:
        """The greedy torque law (N m, HSS), NREL 5-MW's (Jonkman et al. 2009 §7.4): 0 at the
        lowest speed, a line up to K ω_g² at 30 % above it (region 1½: the rotor is never
        braked below its lowest speed; it idles there), K ω_g² (region 2), then region 2½, a
        line of 10 % slip up to rated torque at rated speed."""
        c = self.cfg
        w_rated_g = c.gearbox_ratio * self.w_rated
        w_min_g = c.gearbox_ratio * self.w_min
        w_15_g = (1.0 + REGION_15_SPAN) * w_min_g
        region2 = self.K_opt * w_g**2
        ramp = self.K_opt * w_15_g**2 * (w_g - w_min_g) / max(w_15_g - w_min_g, 1e-9)
        region2 = np.maximum(np.minimum(region2, ramp), 0.0)
        if self.rated_power_W <= 0:
            return region2
        t_rated = self.rated_power_W / (c.generator_efficiency * w_rated_g)
        w_sync = w_rated_g / (1.0 + REGION_25_SLIP)
        line = t_rated * (w_g - w_sync) / (w_rated_g - w_sync)
        return np.minimum(np.maximum(region2, line), t_rated)

    def pitch_feedforward_deg(self, cp_target: np.ndarray, U_disk_mps: np.ndarray) -> np.ndarray:
        """The pitch (deg) at which the rotor, at its present tip-speed ratio, has the disk power
        coefficient ``cp_target`` (C'_P = C'_T): the smallest table pitch with C'_P ≤ target,
        0 when even zero pitch gives less. With it the aerodynamic power (and thrust) follow the
        power reference as the reference moves, not only after the rotor has run off its speed
        reference; the speed PI corrects what the tables miss."""
        lam = self.omega * self.R / np.maximum(U_disk_mps, 0.1)
        pts = np.column_stack([np.repeat(lam, BETA_GRID_DEG.size),
                               np.tile(BETA_GRID_DEG, self.n)])
        cp = self.cpp(pts).reshape(self.n, BETA_GRID_DEG.size)
        below = cp <= cp_target[:, None]
        j = np.where(below.any(axis=1), np.argmax(below, axis=1), BETA_GRID_DEG.size - 1)
        # linear between the table pitch above the target and the one below it
        j0 = np.maximum(j - 1, 0)
        c0, c1 = cp[np.arange(self.n), j0], cp[np.arange(self.n), j]
        frac = np.clip((c0 - cp_target) / np.maximum(c0 - c1, 1e-12), 0.0, 1.0)
        beta = BETA_GRID_DEG[j0] + frac * (BETA_GRID_DEG[j] - BETA_GRID_DEG[j0])
        return np.where(j == 0, 0.0, beta)

    def _pitch(self, err_g: np.ndarray, beta_ff_deg: np.ndarray) -> None:
        """Gain-scheduled PI on the generator-speed error (rad/s) above a feedforward pitch
        (deg), rate- and range-limited."""
        c = self.cfg
        gk = 1.0 / (1.0 + self.beta_deg / c.pitch_schedule_deg)
        self.pitch_int += self.dt_s * err_g
        # anti-windup: the integral never asks for pitch outside [0, 90]°
        hi = math.radians(90.0) / max(c.pitch_ki, 1e-12)
        self.pitch_int = np.clip(self.pitch_int, 0.0, hi / np.maximum(gk, 1e-6))
        cmd = np.maximum(np.degrees(gk * (c.pitch_kp_s * err_g + c.pitch_ki * self.pitch_int)),
                         beta_ff_deg)
        rate = c.pitch_rate_deg_per_s * self.dt_s
        self.beta_deg = np.clip(np.clip(cmd, self.beta_deg - rate, self.beta_deg + rate),
                                0.0, 90.0)

    def state(self) -> dict[str, np.ndarray]:
        return {"rotor_omega": self.omega.copy(), "rotor_torque": self.torque_Nm.copy(),
                "rotor_beta": self.beta_deg.copy(), "rotor_pitch_int": self.pitch_int.copy(),
                "rotor_power_ref": self.power_ref_W.copy(), "rotor_U_ref": self.U_ref_mps.copy(),
                "rotor_model_version": np.array(ROTOR_MODEL_VERSION)}

    def set_state(self, snap: dict[str, np.ndarray]) -> None:
        """Continue from :meth:`state`; a snapshot of another rotor model version (or none) is
        refused (ValueError), so a cache built by an older model is rebuilt."""
        version = snap.get("rotor_model_version")
        if version is None or int(version) != ROTOR_MODEL_VERSION:
            raise ValueError(f"snapshot of rotor model version {version}, this is "
                             f"{ROTOR_MODEL_VERSION}")
        for key in ("rotor_omega", "rotor_torque", "rotor_beta", "rotor_pitch_int",
                    "rotor_power_ref", "rotor_U_ref"):
            if np.shape(snap[key]) != (self.n,):
                raise ValueError(f"snapshot {key!r} does not have {self.n} entries")
        self.omega = np.array(snap["rotor_omega"], dtype=float)
        self.torque_Nm = np.array(snap["rotor_torque"], dtype=float)
        self.beta_deg = np.array(snap["rotor_beta"], dtype=float)
        self.pitch_int = np.array(snap["rotor_pitch_int"], dtype=float)
        self.power_ref_W = np.array(snap["rotor_power_ref"], dtype=float)
        self.U_ref_mps = np.array(snap["rotor_U_ref"], dtype=float)
