"""The scenario format: built-ins load, bad input is refused naming the key and the range."""

from __future__ import annotations

import tomllib

import pytest

from wfdmpc.config import (
    BUILTIN_SCENARIOS,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
    scenario_to_toml,
    with_overrides,
)
from wfdmpc.config.builtin import builtin_scenario_dict


@pytest.mark.parametrize("name", list(BUILTIN_SCENARIOS))
def test_builtin_round_trips_through_toml(name, tmp_path):
    scenario = load_scenario(name)
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(scenario))
    assert load_scenario(path) == scenario


def test_paper_farm_numbering_follows_the_paper():
    t = load_scenario("paper-9ms").plant.turbines
    assert t.count == 64
    # WT1..WT8: one line along the flow, upstream to downstream (same y, x increasing)
    assert len(set(t.y[:8])) == 1 and t.x[:8] == sorted(t.x[:8])
    assert t.x[1] - t.x[0] == pytest.approx(632.0)
    assert t.y[8] - t.y[0] == pytest.approx(379.2)
    # WT25..WT32 (indices 24..31) are the fourth line
    assert t.y[24] == pytest.approx(400.0 + 3 * 379.2)


def test_wfsim_case_has_wfsim_parameters():
    p = load_scenario("wfsim-9turb").plant
    assert (p.mesh.Nx, p.mesh.Ny, p.mesh.Lx, p.mesh.Ly) == (100, 42, 2518.8, 1558.4)
    assert p.turbines.rated_power_W == 0.0 and p.site.turbulence_intensity == 0.0
    assert (p.turbines.powerscale, p.turbines.forcescale) == (0.99, 1.9)


def _refused(data):
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(data)
    return str(err.value)


def test_unknown_key_is_refused_with_suggestion():
    data = builtin_scenario_dict("wfsim-9turb")
    data["plant"]["mesh"]["Nxx"] = 3
    msg = _refused(data)
    assert "plant.mesh.Nxx" in msg and "did you mean 'Nx'" in msg


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("mesh", "Nx", 2, "≥ 5"),
        ("site", "u_inf", -3.0, "> 0"),
        ("site", "u_inf", float("nan"), "finite"),
        ("site", "rho_air_kgm3", "1.2", "valid number"),
        ("turbines", "diameter", 0.0, "> 0"),
    ],
)
def test_out_of_range_values_name_key_and_range(section, key, value, needle):
    data = builtin_scenario_dict("wfsim-9turb")
    data["plant"][section][key] = value
    msg = _refused(data)
    assert f"plant.{section}.{key}" in msg and needle in msg


def test_turbine_outside_domain_is_refused():
    data = builtin_scenario_dict("wfsim-9turb")
    data["plant"]["turbines"]["x"][4] = 3000.0
    assert "turbines.x[4]" in _refused(data)


def test_mesh_too_coarse_for_rotor_is_refused():
    data = builtin_scenario_dict("wfsim-9turb")
    data["plant"]["mesh"]["Ny"] = 12
    assert "too coarse" in _refused(data)


def test_mismatched_layout_is_refused():
    data = builtin_scenario_dict("wfsim-9turb")
    data["plant"]["turbines"]["y"].pop()
    assert "9 entries but y has 8" in _refused(data)


def test_overrides_apply_and_validate():
    s = with_overrides(load_scenario("paper-9ms"), ["w=1e4", "s=1", "M=5", "mode=distributed"])
    assert (s.control.w, s.control.s, s.control.horizon, s.control.mode) == (
        1e4, 1.0, 5, "distributed")
    with pytest.raises(ScenarioError, match=r"control\.s"):
        with_overrides(s, ["s=2"])
    with pytest.raises(ScenarioError, match="unknown key"):
        with_overrides(s, ["control.ww=1"])


def test_toml_dump_is_valid_toml_with_comments():
    text = scenario_to_toml(load_scenario("paper-12ms"))
    assert "# mean inflow speed along x" in text
    assert tomllib.loads(text)["plant"]["site"]["u_inf"] == 12.0


def test_duration_must_be_whole_steps():
    data = builtin_scenario_dict("wfsim-9turb")
    data["run"] = {"duration_s": 10.5}
    assert "whole number of steps" in _refused(data)
