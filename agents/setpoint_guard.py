"""The plant's guard on what it applies: an agent's claimed C'_T, and its power setpoint P*.

A setpoint carries two numbers: ``ct_command`` c, the C'_T the agent planned (the first command
of its QP solution), and ``power_setpoint_W`` P*, the power it asks its turbine for. An honest
agent computes P* from c with its *estimated* disk speed Û (``control.setpoint``: ``command``,
P* = κ_P Û³ c; ``paper-eq12``, P* = κ_P Û³ (a ĉ_f + (1 − a) c) with its filtered applied C'_T
ĉ_f). The turbine converts P* back with its *true* disk speed and clips the result to its own
range and rating (:func:`plant.actuator.ct_from_power`; the guard leaves that to the turbine).
The guard used to check the C'_T that P* implies at the true speed against the bounds and the
rate limit; under ambient turbulence that one swings with U³ (on paper-9ms its step reached 0.84
against dct_max = 0.2, in the centralized loop as well), and the guard clamped 639 honest
setpoints of a 300-s run, 1.3 % of RMS tracking. Now it checks each number against what an
honest agent can send:

* **the claim**, exactly: c must lie in ``[ct_min, ct_max]`` (else a *bound* violation) and
  within ``dct_max`` of the command the plant holds for the turbine (``ct_held``, which the agent
  receives as its rate limit's base; else a *rate* violation), up to :data:`CLAIM_TOLERANCE`.
  The agent's QP has exactly these constraints; in 300-s runs of paper-9ms and paper-12ms
  (19 200 setpoints each) the largest excess was 4e-16, so solver rounding is all it covers.
* **the power**, for consistency with the (admitted) claim: P* must lie in
  ``[κ_P max(U_lo − δ, 0)³ c_lo, κ_P (U_hi + δ)³ c_hi]`` (else a *power* violation). U_lo and
  U_hi are the smallest and largest true disk speed in the turbine's last ``window_steps + 1``
  measurements (the speeds its agent's filter was fed, before the sensor noise). c_lo = c_hi = c
  for the ``command`` form; for ``paper-eq12`` they are a ĉ + (1 − a) c over ĉ in the window's
  applied C'_T, widened by :data:`APPLIED_CT_TOLERANCE`.

Where the numbers come from. The window is the filter's ``gate_recovery_steps`` (3): a filter
that rejects a reading holds its estimate, at most that many steps in a row, so an honest Û is a
recent speed but not necessarily the latest one. Without gate recovery the window is
:data:`NO_RECOVERY_WINDOW_STEPS` (not measured). δ = :data:`SPEED_TOLERANCE_MPS` is the filter's
own error. Logged from every honest setpoint of unguarded 300-s runs (paper-9ms, paper-12ms,
paper-9ms with ``paper-eq12``; wfsim-9turb for 120 s with a kill, a restart and a freeze), Û was
0.027–0.043 m/s RMS from the latest true speed, but up to 1.18 m/s away from it during holds. It
was at most 0.081 (paper-9ms), 0.097 (paper-12ms) and 0.087 m/s (wfsim-9turb) outside the
window's range. A window of 2 needed 0.125 m/s, 1 needed 0.98, 0 needed 1.18. Replaying this
guard on those logs, the smallest δ that passes every honest setpoint is 0.1 m/s (0.08 with
``paper-eq12``, which then needs no C'_T tolerance; 0.01 suffices at δ = 0.03). δ = 0.25 m/s is
2.5 times that. Against the noisy
reading (σ = 0.2 m/s) instead of the true speed, Û − reading reached 1.0 m/s.

In the run's first ``window_steps`` steps the plant has not yet seen the speeds before the run,
which a filter continued from the warm-up may still hold. δ then widens by ``unseen_speed_mps``,
:data:`UNSEEN_SIGMAS` times the inflow's turbulence σ (TI · u_inf). On paper-12ms two filters
held a warm-up estimate 0.98 m/s above the first measured speed; the replay needs 0.9 m/s there
(0.75 σ).

A violating setpoint is replaced by the nearest one an honest agent could have sent. The claim
is clamped into ``[ct_min, ct_max] ∩ [ct_held − dct_max, ct_held + dct_max]``, and P* is scaled
with it (c/c_claimed) and clipped into the band above. A setpoint that passes is applied as sent,
bit for bit. A compromised agent can still do what an honest one may: move its claim by dct_max
a step, and ask for the power of a speed its rotor saw in the last few seconds (± δ). Whether it
planned *that* command is for the aggregator's checks to see (:mod:`agents.plausibility`, the
verification and the audit of its iterates), not the plant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from wfdmpc.control.setpoint import SETPOINT_FORMS
from wfdmpc.estimator.settings import EstimatorSettings

CLAIM_TOLERANCE = 1e-9  # on the claimed C'_T's bounds and rate (measured excess: 4e-16)
SPEED_TOLERANCE_MPS = 0.25  # δ: the filter's error outside the window's speeds (needs ≥ 0.1)
APPLIED_CT_TOLERANCE = 0.05  # paper-eq12: ĉ_f outside the window's applied C'_T (needs ≤ 0.01)
NO_RECOVERY_WINDOW_STEPS = 10  # a filter without gate recovery may hold longer (not measured)
UNSEEN_SIGMAS = 2.0  # the run's first steps: the speeds before it, in turbulence σ (needs 0.75)


@dataclass(frozen=True)
class Admitted:
    """What the plant applies for one setpoint: power (W) and the C'_T command it stands for
    (the claim, admitted or clamped), and which checks it failed."""

    power_W: float
    ct: float
    bound_violation: bool  # the claimed C'_T outside [ct_min, ct_max]
    rate_violation: bool  # ... more than dct_max from the held command
    power_violation: bool  # P* outside what the (admitted) claim makes at the recent speeds

    @property
    def clamped(self) -> bool:
        return self.bound_violation or self.rate_violation or self.power_violation


@dataclass(frozen=True)
class SetpointGuard:
    """Limits of one farm: C'_T range and rate, κ_P (W·s³/m³), the setpoint form and the C'_T
    lag pole a (``paper-eq12``), and the filter's hold window (steps)."""

    ct_min: float
    ct_max: float
    dct_max: float
    kappa_P: float
    setpoint_form: str = "command"
    lag_a: float = 0.0
    window_steps: int = 3
    unseen_speed_mps: float = 0.0
    speed_tolerance_mps: float = SPEED_TOLERANCE_MPS
    applied_ct_tolerance: float = APPLIED_CT_TOLERANCE

    def __post_init__(self) -> None:
        if self.setpoint_form not in SETPOINT_FORMS:
            raise ValueError(f"setpoint_form = {self.setpoint_form!r} is unknown "
                             f"(allowed: {', '.join(SETPOINT_FORMS)})")
        if self.window_steps < 0:
            raise ValueError(f"window_steps = {self.window_steps} is out of range (allowed: ≥ 0)")
        if not (math.isfinite(self.unseen_speed_mps) and self.unseen_speed_mps >= 0.0):
            raise ValueError(f"unseen_speed_mps = {self.unseen_speed_mps} is out of range "
                             "(allowed: ≥ 0 m/s)")
        if not 0.0 <= self.lag_a < 1.0:
            raise ValueError(f"lag_a = {self.lag_a} is out of range (allowed: [0, 1))")

    @property
    def history_length(self) -> int:
        """How many of a turbine's latest measurements :meth:`admit` wants."""
        return self.window_steps + 1

    def power_band_W(self, ct: float, U_recent_mps: Sequence[float],
                     ct_applied_recent: Sequence[float]) -> tuple[float, float]:
        """(lowest, highest) P* (W) an honest agent sends for the command ``ct`` when the
        turbine's last true disk speeds (m/s) and applied C'_T were these (latest last)."""
        d = self.speed_tolerance_mps
        if len(U_recent_mps) < self.history_length:  # the run's first steps: speeds unseen
            d += self.unseen_speed_mps
        u_lo, u_hi = max(min(U_recent_mps) - d, 0.0), max(U_recent_mps) + d
        c_lo = c_hi = ct
        if self.setpoint_form == "paper-eq12":
            a, r = self.lag_a, self.applied_ct_tolerance
            f_lo = min(max(min(ct_applied_recent) - r, self.ct_min), self.ct_max)
            f_hi = min(max(max(ct_applied_recent) + r, self.ct_min), self.ct_max)
            c_lo, c_hi = a * f_lo + (1 - a) * ct, a * f_hi + (1 - a) * ct
        return self.kappa_P * u_lo**3 * c_lo, self.kappa_P * u_hi**3 * c_hi

    def admit(self, power_W: float, ct_claimed: float, ct_held: float,
              U_recent_mps: Sequence[float], ct_applied_recent: Sequence[float]) -> Admitted:
        """Check a setpoint (P* in W, the claimed C'_T) of a turbine whose held command is
        ``ct_held`` and whose latest true disk speeds (m/s) and applied C'_T were these (at most
        :attr:`history_length`, latest last, at least one); return what to apply."""
        if not U_recent_mps or not ct_applied_recent:
            raise ValueError("admit needs the turbine's latest measurement (U_recent_mps and "
                             "ct_applied_recent are empty)")
        tol = CLAIM_TOLERANCE
        finite = math.isfinite(ct_claimed)
        bound = not finite or not self.ct_min - tol <= ct_claimed <= self.ct_max + tol
        rate = not finite or abs(ct_claimed - ct_held) > self.dct_max + tol
        c = ct_claimed
        if bound or rate:
            lo = max(self.ct_min, ct_held - self.dct_max)
            hi = min(self.ct_max, ct_held + self.dct_max)
            c = min(max(ct_claimed, lo), hi) if finite else min(max(ct_held, lo), hi)
        p_lo, p_hi = self.power_band_W(c, U_recent_mps, ct_applied_recent)
        if not math.isfinite(power_W):
            return Admitted(0.5 * (p_lo + p_hi), c, bound, rate, True)
        p = power_W * c / ct_claimed if (bound or rate) and finite and ct_claimed > 0 else power_W
        power = not p_lo <= p <= p_hi
        if not (bound or rate or power):
            return Admitted(power_W, c, False, False, False)
        return Admitted(min(max(p, p_lo), p_hi), c, bound, rate, power)


def hold_window_steps(settings: EstimatorSettings) -> int:
    """The guard's window for a filter with these settings: its gate recovery (how many
    readings in a row it may reject, holding its estimate), or NO_RECOVERY_WINDOW_STEPS."""
    if settings.gate_probability is not None and settings.gate_recovery_steps is not None:
        return int(settings.gate_recovery_steps)
    return NO_RECOVERY_WINDOW_STEPS


def unseen_speed_mps(turbulence_intensity: float, u_inf_mps: float) -> float:
    """How far (m/s) a filter's estimate may be from every speed the plant has measured in the
    run's first steps, when it holds one of the warm-up's: UNSEEN_SIGMAS turbulence σ."""
    return UNSEEN_SIGMAS * turbulence_intensity * u_inf_mps
