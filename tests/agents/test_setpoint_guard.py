"""The plant's setpoint guard: honest setpoints pass under ambient turbulence, lies do not."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from agents.setpoint_guard import (
    CLAIM_TOLERANCE,
    SPEED_TOLERANCE_MPS,
    SetpointGuard,
    hold_window_steps,
)
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.config.scenario import load_scenario, with_overrides
from wfdmpc.control.observer import estimator_settings, readings_for
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.sensors import Sensors
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.estimator import TurbineEstimator

KAPPA = 1.2e4  # W per (m/s)³
GUARD = SetpointGuard(ct_min=0.1, ct_max=2.0, dct_max=0.2, kappa_P=KAPPA)
U_SEEN = [6.3, 6.0, 5.8, 6.1]  # a rotor's last true disk speeds (m/s), latest last
CT_SEEN = [1.2, 1.2, 1.2, 1.2]
HELD = 1.2


def _admit(p_W: float, ct: float, guard: SetpointGuard = GUARD):
    return guard.admit(p_W, ct, HELD, U_SEEN, CT_SEEN)


@pytest.mark.parametrize("U_est, ct", [(5.8, 1.0), (6.3, 1.4), (5.8 - 0.9 * SPEED_TOLERANCE_MPS,
                                                                  1.4), (6.1, 1.2)])
def test_an_honest_setpoint_passes_bit_for_bit(U_est: float, ct: float) -> None:
    """Any estimate in the window's speeds (± δ) with any claim in the box and rate limit —
    including one at the limit, as the QP's active constraint leaves it."""
    p = KAPPA * U_est**3 * ct
    a = _admit(p, ct)
    assert a.power_W == p and a.ct == ct and not a.clamped


@pytest.mark.parametrize("p_W, ct, want", [
    (1e9, 1.3, "power"),  # 1 GW: far above what the claim makes at these speeds
    (0.0, 1.3, "power"),  # stop the turbine with an honest-looking claim
    (KAPPA * 6.1**3 * 1.3 * 1.6, 1.3, "power"),  # 60 % more, the old guard's band of 2·dct
    (KAPPA * 6.1**3 * 2.3, 2.3, "bound"),  # a claim above ct_max, consistent power
    (KAPPA * 6.1**3 * 0.05, 0.05, "bound"),  # ... below ct_min
    (KAPPA * 6.1**3 * 1.6, 1.6, "rate"),  # a swing of 0.4 against the held 1.2
    (KAPPA * 6.1**3 * 1.0, 1.0 - 1e-6, "rate"),  # just beyond the limit (not solver rounding)
    (math.nan, 1.3, "power"), (KAPPA * 6.1**3 * 1.3, math.nan, "bound"),
])
def test_a_lying_setpoint_is_replaced_by_the_nearest_honest_one(p_W, ct, want) -> None:
    a = _admit(p_W, ct)
    assert a.clamped and {"power": a.power_violation, "bound": a.bound_violation,
                          "rate": a.rate_violation}[want]
    # what is applied is a setpoint an honest agent could have sent: it passes the guard itself
    assert GUARD.ct_min <= a.ct <= GUARD.ct_max and abs(a.ct - HELD) <= GUARD.dct_max + 1e-12
    assert not _admit(a.power_W, a.ct).clamped
    lo, hi = GUARD.power_band_W(a.ct, U_SEEN, CT_SEEN)
    assert lo <= a.power_W <= hi
    assert hi < KAPPA * (max(U_SEEN) + 0.3) ** 3 * 1.4  # at most the fastest speed seen + δ


def test_a_swing_is_clamped_to_the_rate_limit_and_its_power_with_it() -> None:
    U_est = 6.0
    a = _admit(KAPPA * U_est**3 * 1.9, 1.9)  # +0.7 in one step
    assert a.rate_violation and not a.bound_violation and not a.power_violation
    assert a.ct == pytest.approx(HELD + 0.2)
    assert a.power_W == pytest.approx(KAPPA * U_est**3 * 1.4)


def test_solver_rounding_on_an_active_limit_passes() -> None:
    """The QP leaves its claim on an active bound or rate limit up to rounding (4e-16 seen)."""
    for ct, held in ((HELD + 0.2 + 0.5 * CLAIM_TOLERANCE, HELD),
                     (GUARD.ct_min - 0.5 * CLAIM_TOLERANCE, 0.25)):
        assert not GUARD.admit(KAPPA * 6.0**3 * ct, ct, held, U_SEEN, CT_SEEN).clamped


def test_paper_eq12_setpoints_carry_the_filtered_ct() -> None:
    """P* = κ_P Û³ (a ĉ_f + (1 − a) c): checked with ĉ_f in the window's applied C'_T."""
    g = SetpointGuard(ct_min=0.1, ct_max=2.0, dct_max=0.2, kappa_P=KAPPA,
                      setpoint_form="paper-eq12", lag_a=0.82)
    ct_f = 1.21
    honest = KAPPA * 6.0**3 * (0.82 * ct_f + 0.18 * 1.4)
    assert not _admit(honest, 1.4, g).clamped
    as_command = KAPPA * 6.0**3 * 2.0  # a ĉ_f of 2 where the rotor applied 1.2: a lie
    assert _admit(as_command, 1.4, g).power_violation


def test_bad_settings_and_an_empty_window_are_refused() -> None:
    with pytest.raises(ValueError, match="setpoint_form"):
        SetpointGuard(0.1, 2.0, 0.2, KAPPA, setpoint_form="nope")
    with pytest.raises(ValueError, match="window_steps"):
        SetpointGuard(0.1, 2.0, 0.2, KAPPA, window_steps=-1)
    with pytest.raises(ValueError, match="U_recent_mps"):
        GUARD.admit(1e6, 1.2, 1.2, [], [])


@pytest.mark.parametrize("form", ["command", "paper-eq12"])
def test_honest_setpoints_under_ambient_turbulence_are_never_clamped(form: str) -> None:
    """The real chain on a turbulent farm: the plant's noisy sensors, each turbine's own Kalman
    filter (started from a reading, as a restarted agent's), P* from the filter's speed and a
    rate-limited command walk (as any QP plan moves), the turbine converting with its true
    speed. The C'_T that P* implies at the true speed steps well beyond what the guard of
    wfsim-9turb let pass (2 dct_max); the guard passes every setpoint."""
    sc = with_overrides(load_scenario("wfsim-9turb"), [
        "plant.site.turbulence_model=ambient", "plant.site.turbulence_intensity=0.1",
        "plant.time.spinup_s=150.0", "run.warmup_s=0.0", f"control.setpoint={form}"])
    p = qp_parameters(sc)
    settings = estimator_settings(sc)
    guard = SetpointGuard(p.ct_min, p.ct_max, p.dct_max, p.kappa_P, form, p.lag_a,
                          hold_window_steps(settings))
    farm = starting_state(sc).farm
    n, rng, sensors = farm.n_turbines, np.random.default_rng(11), Sensors(sc.sensors)
    m = farm.measure()
    held = np.clip(np.asarray(m.ct_command, float), p.ct_min, p.ct_max)
    filters = [TurbineEstimator(p, settings, U0=float(max(u, 0.5)), ct0=float(c))
               for u, c in zip(m.U_disk_mps, m.ct_applied, strict=True)]
    seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=guard.history_length)
    implied_step_max, clamps = 0.0, 0
    for _ in range(240):
        seen.append((m.U_disk_mps.copy(), m.ct_applied.copy()))
        r = sensors.read(m.power_W, m.thrust_N, m.U_disk_mps, m.ct_applied, m.ct_command)
        p_star = np.empty(n)
        claim = np.clip(held + rng.uniform(-p.dct_max, p.dct_max, n), p.ct_min, p.ct_max)
        for i, f in enumerate(filters):
            est = f.step(float(r.ct_command[i]), **readings_for(
                settings, float(r.power_W[i]), float(r.thrust_N[i]), float(r.ct_applied[i]),
                float(r.U_disk_mps[i])))
            U_est = max(float(est.U_mps), 0.0)
            ct_f = float(np.clip(est.ct_filtered, p.ct_min, p.ct_max))
            p_star[i] = max(float(power_setpoint_W(p, np.array([U_est]), np.array([ct_f]),
                                                   np.array([claim[i]]), form)[0]), 0.0)
            a = guard.admit(p_star[i], float(claim[i]), float(held[i]),
                            [float(u[i]) for u, _ in seen], [float(c[i]) for _, c in seen])
            clamps += int(a.clamped)
        U_now = farm.measure().U_disk_mps  # the speeds the turbines convert P* with
        implied = np.clip(p_star / (p.kappa_P * U_now**3), p.ct_min, p.ct_max)
        implied_step_max = max(implied_step_max, float(np.max(np.abs(implied - m.ct_command))))
        held = claim
        m = farm.step_power(p_star)
    assert implied_step_max > 2 * p.dct_max  # the turbulence the old guard clamped
    assert clamps == 0
