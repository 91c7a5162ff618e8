"""Physically impossible scenarios are refused before anything starts, naming what and why."""

from __future__ import annotations

import pytest

from wfdmpc.config import ScenarioError, load_scenario, with_overrides
from wfdmpc.config.plant import MIN_SPACING_D


def _refused(name: str, sets: list[str]) -> str:
    with pytest.raises(ScenarioError) as err:
        with_overrides(load_scenario(name), sets)
    return str(err.value)


def test_two_turbines_at_the_same_place_refused():
    t = load_scenario("wfsim-9turb").plant.turbines
    x, y = list(t.x), list(t.y)
    x[1], y[1] = x[0], y[0]
    msg = _refused("wfsim-9turb", [f"plant.turbines.x={x}", f"plant.turbines.y={y}"])
    assert "WT1" in msg and "WT2" in msg and "rotors overlap" in msg


def test_rotors_58_m_apart_overlap():
    t = load_scenario("wfsim-9turb").plant.turbines
    x, y = list(t.x), list(t.y)
    x[1], y[1] = x[0] + 58.0, y[0]
    msg = _refused("wfsim-9turb", [f"plant.turbines.x={x}", f"plant.turbines.y={y}"])
    assert "rotors overlap" in msg and "58.0 m" in msg and "126.4" in msg


def test_closer_than_minimum_spacing_refused_with_the_reason():
    t = load_scenario("wfsim-9turb").plant.turbines
    x, y = list(t.x), list(t.y)
    gap = 1.5 * t.diameter  # not overlapping, but closer than 2 D
    x[3], y[3] = x[0] + gap, y[0]
    msg = _refused("wfsim-9turb", [f"plant.turbines.x={x}", f"plant.turbines.y={y}"])
    assert "minimum spacing" in msg and "WT1" in msg and "WT4" in msg
    assert "induction zone" in msg


def test_exactly_minimum_spacing_accepted():
    s = load_scenario("wfsim-9turb")
    t = s.plant.turbines
    x, y = list(t.x), list(t.y)
    x[3], y[3] = x[0] + MIN_SPACING_D * t.diameter + 1e-6, y[0]
    with_overrides(s, [f"plant.turbines.x={x}", f"plant.turbines.y={y}"])


@pytest.mark.parametrize("ct_initial", [5.0, 0.05])
def test_ct_initial_outside_the_command_range_refused(ct_initial):
    msg = _refused("paper-9ms", [f"plant.turbines.ct_initial={ct_initial}"])
    assert "ct_initial" in msg and "[ct_min, ct_max] = [0.1, 2.0]" in msg


def test_rated_power_below_the_ct_min_floor_refused():
    # at 12 m/s and ct_min = 0.1 a 126.4 m rotor makes 1.29 MW: a 1 MW cap cannot be held
    msg = _refused("paper-12ms", ["plant.turbines.rated_power_W=1e6"])
    assert "rated_power_W" in msg and "ct_min" in msg and "u_inf" in msg
    # without a cap (0) the same turbines are fine
    with_overrides(load_scenario("paper-12ms"), ["plant.turbines.rated_power_W=0.0"])


@pytest.mark.parametrize("name", ["wfsim-9turb", "paper-9ms", "paper-12ms"])
def test_builtin_scenarios_pass(name):
    load_scenario(name)
