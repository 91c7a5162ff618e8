"""The aggregator's plausibility check of an agent's claimed powers, and its liar count.

An agent's local QP models its turbine's power as ``P(k) = κ_P U³ ĉ(k)`` with ĉ between ct_min and
ct_max, so a claimed power outside ``[(1 − rel) κ_P (U_lo − δ)³ ct_min − abs, (1 + rel) κ_P (U_hi +
δ)³ ct_max + abs]`` is not an honest iterate: it is dropped and counted. U_lo and U_hi come from
what the *plant* published for that turbine (an agent cannot change them): its measured disk speed
and the speed its measured power implies at the applied C'_T, ``(P_meas / (κ_P ĉ))^(1/3)`` (the
reading the agent's estimator uses); they are the smaller and the larger of the two, over the
turbine's last few measurements (:class:`RecentBounds`: an honest estimate lags a fast change).
Rated power is no bound here: an ADMM iterate's power may exceed it while the price has not yet
enforced the cap.
δ (:data:`SPEED_TOLERANCE_MPS`) is the estimator's honest error in speed: on wfsim-9turb (Û/U)³
ranged 0.92..1.02, but deep in the 256-turbine farm, where rotors see 1.3–4 m/s, the filter
overshot the larger of the two measured speeds by up to 0.27 m/s, which is +42 % in U³ (a purely
relative tolerance there dropped honest agents); ``rel`` covers the power sensor's noise (1 %) with
margin, ``abs`` the solver's tolerance. Each lie takes the agent out of the step at once, as if it
had left (the step re-opens over the others); with :data:`LIE_LIMIT` lies it is excluded for the
rest of the run (its turbine holds its last setpoint); an agent that lies once in a while still
cannot move the farm, since every lie is dropped. A lie is one strike per step, and the agent
sits out the rest of that step (the step's re-opening does not take it back); strikes count
steps in a row (a step completed honestly clears them), so a passing bad estimate of an honest
agent is not taken for lying. An iterate no honest agent can send
(:func:`impossible_iterate`: a negative squared norm or gain, Anderson parts too long) is a lie
of the same kind. A lie this envelope cannot see (on the
consensus: the agent's states, its residual scalars) shows as a verification gap, and the
aggregator's audit (:mod:`agents.audit`) names and excludes its author.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np

from wfdmpc.admm.batch import IterateBlock
from wfdmpc.admm.messages import SQUARED_NORM_FIELDS, LocalIterate

REL_TOLERANCE = 0.1
SPEED_TOLERANCE_MPS = 0.5
ABS_TOLERANCE_W = 1e4
LIE_LIMIT = 3
LIES_REASON = "implausible iterates"  # excluded after LIE_LIMIT implausible iterates
AUDIT_REASON = "failed the audit"  # its reports are not what its own replay gives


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
        return bool(rows_within(np.asarray(power_W, dtype=float)[None, :], np.array([lo]),
                                np.array([hi]))[0])


class RecentBounds:
    """Each turbine's plausible power range over its last ``window + 1`` measurements: the
    lowest low and the highest high of :meth:`PowerEnvelope.bounds_W` over them. An honest
    estimate is a recent speed, not necessarily the latest one: a filter lags a fast change
    (and holds its estimate through up to ``window`` rejected readings, the setpoint guard's
    window, :func:`agents.setpoint_guard.hold_window_steps`). Against the latest measurement
    alone, 4 honest agents of the 900-s paper-9ms run were dropped as liars: at 4 m/s deep in
    the farm U fell 4.58 → 3.98 m/s in two steps while the filter still said 5.06."""

    def __init__(self, n_turbines: int, window: int) -> None:
        if window < 0:
            raise ValueError(f"window = {window} is out of range (allowed: ≥ 0 steps)")
        self._lo: list[deque[float]] = [deque(maxlen=window + 1) for _ in range(n_turbines)]
        self._hi: list[deque[float]] = [deque(maxlen=window + 1) for _ in range(n_turbines)]

    def push(self, turbine: int, lo_W: float, hi_W: float) -> tuple[float, float]:
        """Take turbine ``turbine``'s newest (low, high); return its range over the window."""
        self._lo[turbine].append(lo_W)
        self._hi[turbine].append(hi_W)
        return min(self._lo[turbine]), max(self._hi[turbine])


def rows_within(power_W: np.ndarray, lo_W: np.ndarray, hi_W: np.ndarray) -> np.ndarray:
    """Per row of claimed powers (K, M): every entry inside that row's [lo, hi] (K,) each,
    from :meth:`PowerEnvelope.bounds_W` → bool (K,)."""
    return np.asarray(((power_W >= lo_W[:, None]) & (power_W <= hi_W[:, None])).all(axis=1),
                      dtype=bool)


def impossible_rows(block: IterateBlock, anderson_memory: int) -> np.ndarray:
    """:func:`impossible_iterate` for the rows of a block (bool (K,)): a negative squared norm
    or gain, or Anderson parts longer than the memory (a block's rows have one length, and
    two equal ones: its other cases cannot occur in a block)."""
    bad = np.asarray((block.gains < 0).any(axis=1) | (block.squared_norms < 0).any(axis=1),
                     dtype=bool)
    if block.gram_row.shape[1] > anderson_memory:
        bad[:] = True
    return bad




def impossible_iterate(it: LocalIterate, anderson_memory: int) -> str | None:
    """Why no honest agent can have sent ``it`` (None: it can): a negative squared norm (the
    coordinator takes its square root), a negative gain α_i or α_i²/ρ_i (the price's
    denominator 1 + 2q Σ α_i²/ρ_i must stay ≥ 1), or Anderson parts longer than the memory or
    of two lengths (the coordinator's Gram matrix is that size)."""
    for name in SQUARED_NORM_FIELDS:
        if getattr(it, name) < 0:
            return f"{name} = {getattr(it, name)!r} < 0"
    if it.gain_power_W < 0 or it.price_gain < 0:
        return f"gains ({it.gain_power_W!r}, {it.price_gain!r}) must be ≥ 0"
    if it.gram_row.size != it.gram_rhs.size or it.gram_row.size > anderson_memory:
        return (f"Anderson parts of {it.gram_row.size} and {it.gram_rhs.size} values "
                f"(allowed: equal, ≤ {anderson_memory})")
    return None


@dataclass
class LiarBook:
    """Implausible iterates per turbine; who has reached :data:`LIE_LIMIT` is excluded, and so
    is at once an agent whose reports the aggregator's audit contradicts (:mod:`agents.audit`).
    ``reasons``: why each excluded turbine is (:data:`LIES_REASON` or :data:`AUDIT_REASON`)."""

    lies: Counter[int] = field(default_factory=Counter)
    excluded: set[int] = field(default_factory=set)
    reasons: dict[int, str] = field(default_factory=dict)
    benched: dict[int, int] = field(default_factory=dict)  # turbine -> step it is out of

    def lied(self, turbine: int, step: int) -> bool:
        """Count a dropped iterate of ``step``: one strike per step (the agent is out of the
        rest of that step, see :meth:`out_of`); True when this one makes ``turbine`` excluded.
        Strikes count steps in a row: a step the agent completes honestly clears them
        (:meth:`clean`), so an honest agent with a passing bad estimate (a filter starting
        again) is not excluded, while every lie is still dropped."""
        if self.benched.get(turbine) == step:
            return False
        self.benched[turbine] = step
        self.lies[turbine] += 1
        if self.lies[turbine] >= LIE_LIMIT:
            return self.exclude(turbine, LIES_REASON)
        return False

    def out_of(self, turbine: int, step: int) -> bool:
        """True while ``turbine`` sits out the step in which it lied."""
        return self.benched.get(turbine) == step

    def clean(self, turbine: int) -> None:
        """``turbine`` took part in a finished step without a lie: its strikes are cleared."""
        self.lies.pop(turbine, None)

    def exclude(self, turbine: int, reason: str) -> bool:
        """Exclude ``turbine`` for good; True if it was not excluded before."""
        if turbine in self.excluded:
            return False
        self.excluded.add(turbine)
        self.reasons[turbine] = reason
        return True
