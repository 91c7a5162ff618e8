"""Bad plant input is refused before anything runs, naming the field and the allowed range."""

from __future__ import annotations

import math

import pytest

from wfdmpc.config import ScenarioError, scenario_from_dict
from wfdmpc.config.builtin import builtin_scenario_dict


def _refused(edit) -> str:
    data = builtin_scenario_dict("wfsim-9turb")
    edit(data["plant"])
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(data)
    return str(err.value)


def _set(section, key, value):
    def edit(plant):
        plant[section][key] = value
    return edit


def test_turbine_outside_the_domain():
    msg = _refused(_set("turbines", "x", [404.8, 402.4, 400.0, 1036.8, 1034.4, 1032.0, 1668.8,
                                          1666.3, 3000.0]))
    assert "turbines.x[8] = 3000.0 m is outside the domain" in msg
    msg = _refused(_set("turbines", "y", [1158.4, 779.2, 30.0, 1154.3, 775.2, 396.0, 1150.3,
                                          771.1, 391.9]))
    assert "turbines.y[2] = 30.0 m puts the rotor outside the domain" in msg


def test_rotor_on_the_inflow_or_side_boundary_cells():
    msg = _refused(_set("turbines", "x", [30.0, 402.4, 400.0, 1036.8, 1034.4, 1032.0, 1668.8,
                                          1666.3, 1663.9]))
    assert "turbines.x[0] = 30.0 m is too close to the inflow or outflow" in msg
    msg = _refused(lambda p: p["turbines"].update(
        {"x": [1000.0], "y": [64.0], "diameter": 126.4}))
    assert "turbines.y[0] = 64.0 m puts rotor rows 0..3 on the side boundary" in msg


def test_mesh_too_coarse_for_a_rotor():
    msg = _refused(_set("mesh", "Ny", 20))
    assert "mesh too coarse to resolve a rotor" in msg and "need Ny ≥" in msg
    msg = _refused(_set("mesh", "Nx", 15))
    assert "mesh too coarse along x" in msg


@pytest.mark.parametrize(("section", "key", "value", "needle"), [
    ("site", "u_inf", -3.0, "plant.site.u_inf"),
    ("site", "u_inf", math.nan, "plant.site.u_inf"),
    ("site", "rho_air_kgm3", 0.0, "plant.site.rho_air_kgm3"),
    ("site", "lm_slope", -0.1, "plant.site.lm_slope"),
    ("site", "turbulence_intensity", math.inf, "plant.site.turbulence_intensity"),
    ("turbines", "diameter", -126.4, "plant.turbines.diameter"),
    ("turbines", "forcescale", math.nan, "plant.turbines.forcescale"),
    ("turbines", "rated_power_W", -1.0, "plant.turbines.rated_power_W"),
    ("turbines", "tau_s", -5.0, "plant.turbines.tau_s"),
    ("time", "h", 0.0, "plant.time.h"),
    ("time", "momentum_dt_factor", 1.5, "plant.time.momentum_dt_factor"),
    ("mesh", "Lx", math.nan, "plant.mesh.Lx"),
])
def test_negative_or_nan_values(section, key, value, needle):
    msg = _refused(_set(section, key, value))
    assert needle in msg and "allowed" in msg


def test_bad_numerics():
    msg = _refused(lambda p: p.update({"numerics": {"stress_stencil": "central"}}))
    assert "plant.numerics.stress_stencil" in msg
    msg = _refused(lambda p: p.update({"numerics": {"first_step_relaxation": 0.0}}))
    assert "plant.numerics.first_step_relaxation" in msg and "allowed" in msg
    msg = _refused(lambda p: p.update({"numerics": {"outer_iteration": 2}}))
    assert "did you mean 'outer_iterations'" in msg
