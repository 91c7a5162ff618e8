"""The dF split: with F = κ C'_T U², a still wind puts all of dF on the controller, a fixed
C'_T all on the wind; the window's thirds see the reference's level."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.metrics.loads import dynamic_load_N, load_equalisation_N
from wfdmpc.report.load_split import thrust_split, window_parts

KAPPA = 0.5 * 1.225 * np.pi * 63.0 ** 2  # ½ ρ A of a 126-m rotor (kg/m)


def _farm(T: int = 120, N: int = 16, seed: int = 1):
    rng = np.random.default_rng(seed)
    U = 8.0 - 0.4 * (np.arange(N) % 8) + 0.3 * rng.standard_normal((T, N))
    ct = 1.0 + 0.1 * (np.arange(N) % 8) + 0.05 * rng.standard_normal((T, N))
    return U, ct


def test_still_wind_puts_all_of_dF_on_the_controller() -> None:
    U, ct = _farm()
    U = np.broadcast_to(U[0], U.shape)
    F = KAPPA * ct * U ** 2
    out = thrust_split(F, U, ct)
    assert out["dF_N"] == pytest.approx(dynamic_load_N(F)[0])
    assert out["dF_controller_N"] == pytest.approx(out["dF_N"], rel=1e-12)
    assert out["dF_wind_N"] == pytest.approx(0.0, abs=1e-9 * out["dF_N"])


def test_fixed_ct_puts_all_of_dF_on_the_wind_and_columns_are_along_the_flow() -> None:
    U, ct = _farm()
    ct = np.broadcast_to(ct[0], ct.shape)
    F = KAPPA * ct * U ** 2
    out = thrust_split(F, U, ct)
    assert out["dF_wind_N"] == pytest.approx(out["dF_N"], rel=1e-12)
    assert out["dF_controller_N"] == 0.0
    # turbine i is column i % 8: columns 0 and 8 of a 2 × 8 farm share column 0
    assert out["ct_by_column"][3] == pytest.approx(np.mean(ct[:, [3, 11]]))
    assert out["F_by_column_N"][0] > out["F_by_column_N"][7]  # upstream sees more wind


def test_both_moving_parts_add_up_to_first_order() -> None:
    U, ct = _farm()
    U = 8.0 + 0.01 * np.cumsum(np.ones_like(U), axis=0)  # slow ramp: small steps
    ct = 1.0 + 0.001 * np.cumsum(np.ones_like(ct), axis=0)
    F = KAPPA * ct * U ** 2
    out = thrust_split(F, U, ct)  # same-sign steps: the RMS of the sum is the sum of the RMS
    assert out["dF_controller_N"] + out["dF_wind_N"] == pytest.approx(out["dF_N"], rel=1e-4)


def test_window_thirds_see_the_reference_level() -> None:
    U, ct = _farm(T=90)
    F = KAPPA * ct * U ** 2
    p_ref = np.repeat([50e6, 60e6, 80e6], 30)
    ct = ct.copy()
    ct[60:, :4] = 2.0  # the last third: a quarter of the turbines at C'_T,max
    parts = window_parts(F, ct, p_ref, 100e6, 2.0)
    assert [q["p_ref_over_available"] for q in parts] == pytest.approx([0.5, 0.6, 0.8])
    assert [q["ct_at_max_pct"] for q in parts] == [0.0, 0.0, 25.0]
    assert [(q["start_step"], q["end_step"]) for q in parts] == [(0, 30), (30, 60), (60, 90)]
    assert parts[1]["eF_N"] == pytest.approx(load_equalisation_N(F[30:60])[0])
    with pytest.raises(ValueError, match="P_ref"):
        window_parts(F, ct, p_ref[:10], 100e6, 2.0)
    with pytest.raises(ValueError, match="equal"):
        thrust_split(F, U[:, :3], ct)
