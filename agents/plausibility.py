"""The aggregator's plausibility check of an agent's claimed powers, and its liar count.

An agent's local QP models its turbine's power as ``P(k) = κ_P U³ ĉ(k)`` with ĉ between ct_min
and ct_max, so a claimed power outside ``[(1 − rel) K_lo ct_min − abs, (1 + rel) K_hi ct_max +
abs]`` is not an honest iterate: it is dropped and counted. ``K = κ_P U³`` comes from what the
*plant* published for that turbine (an agent cannot change it): from its measured disk speed,
``κ_P U_disk³``, and from its measured power at the applied C'_T, ``P_meas / ĉ`` (the reading
the agent's estimator uses); K_lo and K_hi are the smaller and the larger of the two. Rated
power is no bound here: an ADMM iterate's power may exceed it while the price has not yet
enforced the cap. ``rel`` covers the gap between the agent's estimated U and the measured one
(on wfsim-9turb the planned-to-implied command ratio, (Û/U)³, ranged 0.92..1.02) and sensor
noise; ``abs`` the solver's tolerance. Each lie takes the agent out of the step at once, as if it
had left (the step re-opens over the others); with :data:`LIE_LIMIT` lies it is excluded for the
rest of the run (its turbine holds its last setpoint); an agent that lies once in a while still
cannot move the farm, since every lie is dropped.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

REL_TOLERANCE = 0.3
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
        k_U = self.kappa_P * max(U_disk_mps, 0.0) ** 3
        k_P = max(power_meas_W, 0.0) / max(ct_applied, self.ct_min, 1e-6)
        k_lo, k_hi = min(k_U, k_P), max(k_U, k_P)
        return ((1 - REL_TOLERANCE) * k_lo * self.ct_min - ABS_TOLERANCE_W,
                (1 + REL_TOLERANCE) * k_hi * self.ct_max + ABS_TOLERANCE_W)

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
