"""Layout import of the real example files of windIO and FLORIS (tests/data/, with licences):
windIO plant_wind_farm files are read, FLORIS v3 is recognised and refused, and a turbine that
differs from the scenario's rotor is carried over (or refused), never replaced silently."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wfdmpc.cli import main
from wfdmpc.layout import LayoutError, import_layout, read_layout

DATA = Path(__file__).parents[1] / "data"
WINDIO = DATA / "windio" / "plant_wind_farm"
FLORIS = DATA / "floris"


def test_licences_travel_with_the_files():
    assert "Apache License" in (DATA / "windio" / "LICENSE").read_text()
    assert "BSD 3-Clause" in (FLORIS / "LICENSE.txt").read_text()


def test_windio_plant_wind_farm_16_turbines_with_their_rotor():
    farm = read_layout(WINDIO / "IEA37_case_study_1_2_wind_farm.yaml")
    assert farm.format == "windIO" and len(farm.x_m) == 16
    assert (farm.diameter_m, farm.rated_power_W, farm.hub_height_m) == (130.0, 3.35e6, 110.0)
    result = import_layout(WINDIO / "IEA37_case_study_1_2_wind_farm.yaml", "paper-9ms")
    t = result.scenario.plant.turbines
    assert t.count == 16 and t.diameter == 130.0 and t.rated_power_W == 3.35e6
    # the layout's shape is kept: pairwise distances equal the file's (no rotation at 270°)
    xy = np.column_stack([t.x, t.y])
    ref = np.column_stack([farm.x_m, farm.y_m])
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
    d_ref = np.linalg.norm(ref[:, None] - ref[None], axis=-1)
    np.testing.assert_allclose(d, d_ref, atol=2e-3)
    assert any("rotor diameter 130 m" in n for n in result.notes)
    assert "hub height 110 m" in result.scenario.description


def test_windio_plant_wind_farm_with_included_turbine_file():
    result = import_layout(WINDIO / "IEA37_case_study_3_wind_farm.yaml", "paper-9ms")
    t = result.scenario.plant.turbines
    assert t.count == 25 and t.diameter == 198.0 and t.rated_power_W == 10e6  # IEA 10 MW


def test_floris_v4_example_carries_the_library_rotor():
    result = import_layout(FLORIS / "examples" / "gch.yaml", "paper-9ms")
    t = result.scenario.plant.turbines
    assert t.count == 3 and t.diameter == 125.88  # nrel_5MW of FLORIS's turbine library
    np.testing.assert_allclose(np.diff(t.x), [630.0, 630.0], atol=1e-3)


def test_floris_15MW_multi_dim_turbine_is_carried_not_replaced():
    result = import_layout(FLORIS / "examples" / "gch_multi_dim_cp_ct.yaml", "paper-9ms")
    t = result.scenario.plant.turbines
    assert t.diameter == 242.24 and t.rated_power_W == 15e6  # not the base's 126.4 m / 5 MW


def test_floris_v3_is_recognised_and_refused_with_the_way_out():
    with pytest.raises(LayoutError) as err:
        read_layout(FLORIS / "v3" / "gch.yaml")
    msg = str(err.value)
    assert "FLORIS v3" in msg and "floris_version: v3.0.0" in msg
    assert "convert_floris_input_v3_to_v4" in msg


def test_unknown_turbine_type_is_refused(tmp_path):
    text = (FLORIS / "examples" / "gch.yaml").read_text().replace("- nrel_5MW", "- my_8MW")
    path = tmp_path / "unknown.yaml"
    path.write_text(text)
    with pytest.raises(LayoutError, match=r"'my_8MW' is a turbine type this importer does not"):
        read_layout(path)


def test_cli_imports_windio_and_refuses_v3(tmp_path, capsys):
    out = tmp_path / "farm.toml"
    assert main(["scenarios", "import", str(WINDIO / "IEA37_case_study_1_2_wind_farm.yaml"),
                 "--output", str(out)]) == 0
    assert "diameter = 130.0" in out.read_text()
    assert main(["scenarios", "import", str(FLORIS / "v3" / "gch.yaml")]) == 2
    err = capsys.readouterr().err
    assert "FLORIS v3" in err and "Traceback" not in err
