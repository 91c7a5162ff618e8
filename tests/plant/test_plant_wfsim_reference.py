"""Regression against WFSim's own output for its 9-turbine case (C'_T = 2, uniform start, 300 s).

The reference (``tests/data/wfsim-9turb-greedy.json``: WFSim's own output, kept in the repository
so that the regression runs in every clean clone) is WFSim's power per turbine for t = 1..300 s.
WFSim reports at t_k the power computed from the flow at the start of step k, as
:class:`plant.farm.WindFarm` does, so step k is compared with entry k directly. Each run takes
well under a second (300 steps of ~2 ms).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plant.farm import WindFarm
from wfdmpc.config import load_scenario, with_overrides

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "wfsim-9turb-greedy.json"


@pytest.fixture(scope="module")
def reference():
    data = json.loads(REFERENCE.read_text())
    power = np.asarray(data["power_W"], dtype=float)  # (9, 300)
    assert power.shape == (9, 300) and data["ct_prime"] == 2.0
    return np.asarray(data["time_s"], dtype=float), power


def _run(overrides: list[str]) -> tuple[np.ndarray, np.ndarray]:
    scenario = with_overrides(load_scenario("wfsim-9turb"), overrides) if overrides else \
        load_scenario("wfsim-9turb")
    farm = WindFarm(scenario.plant, lag=False)  # WFSim has no C'_T lag
    ms = [farm.step_ct(2.0) for _ in range(300)]
    return np.array([m.time_s for m in ms]), np.array([m.power_W for m in ms]).T


def _half_drop_time(t: np.ndarray, power: np.ndarray) -> float:
    """First time (s) the power falls half-way from its t = 21 s value to its final value."""
    return float(t[np.argmax(power < 0.5 * (power[20] + power[-1]))])


def test_wfsim_numerics_reproduce_wfsim(reference):
    """WFSim's own stencil and first-step relaxation: every turbine within 0.3 % at all times."""
    t_ref, P_ref = reference
    t, P = _run(["plant.numerics.stress_stencil=wfsim",
                 "plant.numerics.first_step_relaxation=0.1"])
    np.testing.assert_allclose(t, t_ref)
    assert np.max(np.abs(P / P_ref - 1.0)) < 3e-3  # measured 0.09 %
    assert P[:, -1].sum() == pytest.approx(34.24e6, rel=1e-3)


def test_default_numerics_agree_with_wfsim(reference):
    """The project's default (mirror-symmetric stencil, no first-step relaxation).

    Remaining differences and why: WFSim keeps only 10 % of its first step's solution, which
    delays its start-up by about one step (up to 23 % in the first 3 s, while the induction
    builds); its south-face stress stencil is shifted one node downstream, which changes the far
    wake slightly (row 3 up to 2 %). The developed farm power agrees to 0.2 %.
    """
    t_ref, P_ref = reference
    _, P = _run([])
    farm, farm_ref = P.sum(axis=0), P_ref.sum(axis=0)
    assert farm[-1] == pytest.approx(farm_ref[-1], rel=0.01)  # 34.30 vs 34.24 MW
    after = t_ref >= 20
    assert np.max(np.abs(P[:, after] / P_ref[:, after] - 1.0)) < 0.03
    # the transient's shape: the wake-arrival drop of rows 2 and 3 matches in time and depth
    assert np.max(np.abs(farm[after] - farm_ref[after]) / farm_ref[after]) < 0.01
    for row in (slice(3, 6), slice(6, 9)):
        ours, theirs = P[row].mean(axis=0), P_ref[row].mean(axis=0)
        assert abs(_half_drop_time(t_ref, ours) - _half_drop_time(t_ref, theirs)) <= 2.0
    # rows 1 and 2 are developed at 300 s: per turbine within 0.5 % and 1 %
    np.testing.assert_allclose(P[:3, -1], P_ref[:3, -1], rtol=5e-3)
    np.testing.assert_allclose(P[3:6, -1], P_ref[3:6, -1], rtol=1e-2)
