"""The plant's guard on what it applies: the power setpoint P*, seen as the C'_T it commands.

The turbine-level controller turns P* into ``c = P*/(κ_P U³)`` with its rotor's own disk speed
U, capped at rated power and clipped to the actuator's range. An agent's ``ct_command`` field is
only its claim; what moves the rotor is P*. So the plant checks the C'_T that P* implies:

* below ``(1 − r) ct_min`` or (below rated power) above ``(1 + r) ct_max``: a bound violation;
* more than ``(1 + t) dct_max`` away from the command applied at the previous step: a rate
  violation (``t`` = :data:`FIRST_RATE_TOLERANCE` for a turbine's first setpoint, which follows
  the spin-up's command, one no estimate was involved in);

and clamps a violating command into ``[ct_min, ct_max] ∩ [c_prev − dct_max, c_prev + dct_max]``,
applying the power of the clamped command instead. A setpoint that passes is applied as sent
(bit for bit). ``t`` and ``r`` are there because an honest agent computes P* with its
*estimated* U, the turbine converts with the true one (and the estimate moves while the Kalman
filter settles): on wfsim-9turb the implied command's step reached 0.224 (120 s, centralized)
and 0.28 in the first steps of a distributed run (0.39 from the spin-up command to the first
setpoint), against dct_max = 0.2, and its ratio to the planned command ranged 0.92..1.02; so the
defaults :data:`RATE_TOLERANCE` = 1 (a step of up to 2 dct_max passes) and
:data:`BOUND_TOLERANCE` = 0.15 leave honest setpoints alone and catch gross ones (an attack that
swings C'_T by 1.9 in one step, or P* = 0 / 1 GW). A subtler lie hides in that band; the
aggregator's checks (:mod:`agents.plausibility`) and the verifier see the agent's other
messages.
"""

from __future__ import annotations

from dataclasses import dataclass

RATE_TOLERANCE = 1.0  # on the rate limit, relative to dct_max
FIRST_RATE_TOLERANCE = 2.0  # the same for a turbine's first setpoint (measured: 0.39 = 1.97 dct)
BOUND_TOLERANCE = 0.15  # on the bounds, relative
_U_MIN_MPS = 1e-6  # as the turbine's conversion: no division by a zero speed


@dataclass(frozen=True)
class Admitted:
    """What the plant applies for one setpoint: power (W) and the C'_T it commands."""

    power_W: float
    ct: float
    bound_violation: bool
    rate_violation: bool
    implied_step: float  # |C'_T P* implied − the previous command|, before any clamp

    @property
    def clamped(self) -> bool:
        return self.bound_violation or self.rate_violation


@dataclass(frozen=True)
class SetpointGuard:
    """Limits of one farm: C'_T range and rate, κ_P (W·s³/m³) and rated power (W, 0 = none)."""

    ct_min: float
    ct_max: float
    dct_max: float
    kappa_P: float
    rated_power_W: float
    rate_tolerance: float = RATE_TOLERANCE
    bound_tolerance: float = BOUND_TOLERANCE

    def admit(self, power_W: float, U_disk_mps: float, ct_prev: float,
              first: bool = False) -> Admitted:
        """Check P* (W) for a rotor at ``U_disk_mps`` whose last applied command was
        ``ct_prev`` (``first``: the turbine's first setpoint); return what to apply."""
        k = self.kappa_P * max(U_disk_mps, _U_MIN_MPS) ** 3
        raw = power_W / k
        capped = min(raw, self.rated_power_W / k) if self.rated_power_W > 0 else raw
        r = self.bound_tolerance
        bound = raw < (1 - r) * self.ct_min or capped > (1 + r) * self.ct_max
        c = min(max(capped, self.ct_min), self.ct_max)  # the turbine's own conversion
        t = FIRST_RATE_TOLERANCE if first else self.rate_tolerance
        rate = abs(c - ct_prev) > (1 + t) * self.dct_max
        if not (bound or rate):
            return Admitted(power_W, c, False, False, abs(c - ct_prev))
        step = abs(c - ct_prev)
        c = min(max(c, ct_prev - self.dct_max, self.ct_min), ct_prev + self.dct_max, self.ct_max)
        return Admitted(k * c, c, bound, rate, step)
