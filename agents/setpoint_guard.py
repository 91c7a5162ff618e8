"""The plant's guard on what it applies: the power setpoint P*, seen as the C'_T it commands.

The turbine-level controller turns P* into ``c = P*/(κ_P U³)`` with its rotor's own disk speed
U, capped at rated power and clipped to the actuator's range. An agent's ``ct_command`` field is
only its claim; what moves the rotor is P*. So the plant checks the C'_T that P* implies:

* below ``ct_min − tol`` or (below rated power) above ``ct_max + tol``: a bound violation;
* more than ``dct_max + tol`` away from the command applied at the previous step: a rate
  violation;

and clamps a violating command into ``[ct_min, ct_max] ∩ [c_prev − dct_max, c_prev + dct_max]``,
applying the power of the clamped command instead. A setpoint that passes is applied as sent
(bit for bit). ``tol`` is there because an honest agent computes P* with its *estimated* U, the
turbine converts with the true one: on wfsim-9turb (120 s, centralized) the implied command's
step reached 0.224 against dct_max = 0.2 and its ratio to the planned command 0.92..1.02, so the
default :data:`TOLERANCE_CT` = 0.1 leaves honest setpoints alone and catches gross ones (an
attack that swings C'_T by 1.9 in one step, or P* = 0 / 1 GW).
"""

from __future__ import annotations

from dataclasses import dataclass

TOLERANCE_CT = 0.1
_U_MIN_MPS = 1e-6  # as the turbine's conversion: no division by a zero speed


@dataclass(frozen=True)
class Admitted:
    """What the plant applies for one setpoint: power (W) and the C'_T it commands."""

    power_W: float
    ct: float
    bound_violation: bool
    rate_violation: bool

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
    tolerance_ct: float = TOLERANCE_CT

    def admit(self, power_W: float, U_disk_mps: float, ct_prev: float) -> Admitted:
        """Check P* (W) for a rotor at ``U_disk_mps`` whose last applied command was
        ``ct_prev``; return what to apply."""
        k = self.kappa_P * max(U_disk_mps, _U_MIN_MPS) ** 3
        raw = power_W / k
        capped = min(raw, self.rated_power_W / k) if self.rated_power_W > 0 else raw
        tol = self.tolerance_ct
        bound = raw < self.ct_min - tol or capped > self.ct_max + tol
        c = min(max(capped, self.ct_min), self.ct_max)  # the turbine's own conversion
        rate = abs(c - ct_prev) > self.dct_max + tol
        if not (bound or rate):
            return Admitted(power_W, c, False, False)
        c = min(max(c, ct_prev - self.dct_max, self.ct_min), ct_prev + self.dct_max, self.ct_max)
        return Admitted(k * c, c, bound, rate)
