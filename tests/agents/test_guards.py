"""The aggregator's plausibility check, on numbers (the plant's setpoint guard:
test_setpoint_guard.py)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.plausibility import LIE_LIMIT, LiarBook, PowerEnvelope, RecentBounds

KAPPA = 1.2e4  # W per (m/s)³


def test_claimed_power_outside_the_measured_envelope_is_implausible() -> None:
    env = PowerEnvelope(kappa_P=KAPPA, ct_min=0.1, ct_max=2.0)
    U, ct = 8.0, 1.5
    P_meas = KAPPA * U**3 * ct
    honest = np.full(10, KAPPA * U**3 * 1.9)
    assert env.plausible(honest, U, P_meas, ct)
    assert not env.plausible(honest + 5e6, U, P_meas, ct)  # 5 MW more than real
    assert not env.plausible(np.full(10, -1e6), U, P_meas, ct)
    lo, hi = env.bounds_W(U, P_meas, ct)
    assert lo < KAPPA * U**3 * 0.1 and hi > KAPPA * U**3 * 2.0


@pytest.mark.parametrize("U_meas, U_est", [(1.5, 1.77), (2.0, 2.3), (9.0, 9.45), (9.0, 8.6)])
def test_an_honest_estimate_deep_in_a_wake_is_plausible(U_meas: float, U_est: float) -> None:
    """Deep in the 256-turbine farm (rotors at 1.3–4 m/s) the filter overshot the measured speed
    by up to 0.27 m/s (+42 % in U³): an honest agent planning at ct_max there is not a liar."""
    env = PowerEnvelope(kappa_P=KAPPA, ct_min=0.1, ct_max=2.0)
    ct = 1.5
    P_meas = KAPPA * U_meas**3 * ct
    for plan_ct in (0.1, 2.0):
        assert env.plausible(np.full(10, KAPPA * U_est**3 * plan_ct), U_meas, P_meas, ct)


def test_an_honest_estimate_that_lags_a_fast_drop_is_plausible_over_the_window() -> None:
    """The 900-s paper-9ms run: deep in the farm U fell 4.58 → 4.19 → 3.98 m/s while the
    filter still said 5.06 m/s. Against the latest reading alone the honest agent planning at
    ct_max is a liar; against its turbine's last window + 1 readings it is not. Once the
    window has moved on, the old fast speed no longer covers a claim of it."""
    env = PowerEnvelope(kappa_P=KAPPA, ct_min=0.1, ct_max=2.0)
    recent = RecentBounds(n_turbines=3, window=3)
    ct = 1.5
    claim = np.full(10, KAPPA * 5.06**3 * 2.0)  # planning at ct_max at the lagging estimate
    for U in (4.58, 4.19, 3.98):
        lo, hi = recent.push(1, *env.bounds_W(U, KAPPA * U**3 * ct, ct))
    assert not env.plausible(claim, 3.98, KAPPA * 3.98**3 * ct, ct)  # the latest alone
    assert bool(((claim >= lo) & (claim <= hi)).all())
    for U in (3.98, 3.98, 3.98):  # the window passes: 3.98 m/s cannot stand for 5.06 m/s
        lo, hi = recent.push(1, *env.bounds_W(U, KAPPA * U**3 * ct, ct))
    assert not bool(((claim >= lo) & (claim <= hi)).all())
    assert recent.push(0, 1.0, 2.0) == (1.0, 2.0)  # turbines are apart
    with pytest.raises(ValueError, match="window"):
        RecentBounds(3, -1)


def test_an_agent_is_excluded_at_its_lie_limit_once() -> None:
    book = LiarBook()
    hits = [book.lied(4, step) for step in range(LIE_LIMIT + 2)]
    assert hits == [False] * (LIE_LIMIT - 1) + [True, False, False]
    assert book.excluded == {4}


def test_a_lie_is_one_strike_per_step_and_an_honest_step_clears_strikes() -> None:
    """In the soak, thawed and restarted honest agents (stale filters) were struck three times
    within one step — each re-opening took them back and they 'lied' again — and excluded for
    good. A lie is one strike per step, the agent sits that step out, and only LIE_LIMIT steps
    in a row with lies exclude it."""
    book = LiarBook()
    assert [book.lied(7, 10) for _ in range(5)] == [False] * 5  # one step, one strike
    assert book.out_of(7, 10) and not book.out_of(7, 11)
    for step in range(11, 11 + LIE_LIMIT - 2):
        assert not book.lied(7, step)
    book.clean(7)  # a step it completed honestly
    assert not any(book.lied(7, step) for step in range(20, 20 + LIE_LIMIT - 1))
    assert book.excluded == set()
    assert book.lied(7, 20 + LIE_LIMIT - 1)  # LIE_LIMIT steps in a row
    assert book.excluded == {7}
