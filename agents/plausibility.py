"""The aggregator's plausibility check of an agent's claimed powers, and its liar count.

An agent's local QP models its turbine's power as ``P(k) = κ_P U³ ĉ(k)`` with ĉ between ct_min and
ct_max, so a claimed power outside ``[(1 − rel) κ_P (U_lo − δ)³ ct_min − abs, (1 + rel) κ_P (U_hi +
δ)³ ct_max + abs]`` is not an honest iterate: it is dropped and counted. U_lo and U_hi come from
what the *plant* published for that turbine (an agent cannot change them): its measured disk speed
and the speed its measured power implies at the applied C'_T, ``(P_meas / (κ_P ĉ))^(1/3)`` (the
reading the agent's estimator uses); they are the smaller and the larger of the two. Rated power is
no bound here: an ADMM iterate's power may exceed it while the price has not yet enforced the cap.
δ (:data:`SPEED_TOLERANCE_MPS`) is the estimator's honest error in speed: on wfsim-9turb (Û/U)³
ranged 0.92..1.02, but deep in the 256-turbine farm, where rotors see 1.3–4 m/s, the filter
overshot the larger of the two measured speeds by up to 0.27 m/s, which is +42 % in U³ (a purely
relative tolerance there dropped honest agents); ``rel`` covers the power sensor's noise (1 %) with
margin, ``abs`` the solver's tolerance. Each lie takes the agent out of the step at once, as if it
had left (the step re-opens over the others); with :data:`LIE_LIMIT` lies it is excluded for the
rest of the run (its turbine holds its last setpoint); an agent that lies once in a while still
cannot move the farm, since every lie is dropped.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

REL_TOLERANCE = 0.1
SPEED_TOLERANCE_MPS = 0.5
ABS_TOLERANCE_W = 1e4
LIE_LIMIT = 3


@dataclass(frozen=True)
class PowerEnvelope:
    """κ_P (W·s³/m³) and the C'_T range."""

    kappa_P: float
    ct_min: float
    ct_max: float

    def bounds_W(self, U_disk_mps: float, power_meas_W: float, ct_applied: float
                 ) -> tuple[float, float]:
        """(lowest, highest) plausible power (W) of a rotor whose plant measurement was
        ``U_disk_mps``, ``power_meas_W`` at the applied C'_T ``ct_applied``."""
        u_P = (max(power_meas_W, 0.0) / (self.kappa_P * max(ct_applied, self.ct_min, 1e-6))
               ) ** (1.0 / 3.0)
        u_U = max(U_disk_mps, 0.0)
        u_lo = max(min(u_U, u_P) - SPEED_TOLERANCE_MPS, 0.0)
        u_hi = max(u_U, u_P) + SPEED_TOLERANCE_MPS
        return ((1 - REL_TOLERANCE) * self.kappa_P * u_lo**3 * self.ct_min - ABS_TOLERANCE_W,
                (1 + REL_TOLERANCE) * self.kappa_P * u_hi**3 * self.ct_max + ABS_TOLERANCE_W)

    def plausible(self, power_W: np.ndarray, U_disk_mps: float, power_meas_W: float,
                  ct_applied: float) -> bool:
        lo, hi = self.bounds_W(U_disk_mps, power_meas_W, ct_applied)
        p = np.asarray(power_W, dtype=float)
        return bool(np.all((p >= lo) & (p <= hi)))


@dataclass
class LiarBook:
    """Implausible iterates per turbine; who has reached :data:`LIE_LIMIT` is excluded."""

    lies: Counter[int] = field(default_factory=Counter)
    excluded: set[int] = field(default_factory=set)

    def lied(self, turbine: int) -> bool:
        """Count one dropped iterate; True when this one makes ``turbine`` excluded."""
        self.lies[turbine] += 1
        if self.lies[turbine] >= LIE_LIMIT and turbine not in self.excluded:
            self.excluded.add(turbine)
            return True
        return False
