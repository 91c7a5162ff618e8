"""Layout import: FLORIS v4 and windIO files give the expected turbine coordinates and domain,
and broken files are refused with the key named."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wfdmpc.cli import main
from wfdmpc.config import ScenarioError, load_scenario
from wfdmpc.layout import LayoutError, import_layout, read_layout, rotate_to_flow_x

DATA = Path(__file__).parent / "data"
BASE = load_scenario("paper-9ms")
DX = BASE.plant.mesh.dx_m  # 5678.8 / 224
DY = BASE.plant.mesh.dy_m  # 3454.4 / 91
UP = min(BASE.plant.turbines.x)  # 404.8 m upstream margin
DOWN = BASE.plant.mesh.Lx - max(BASE.plant.turbines.x)  # 850 m
LAT = min(BASE.plant.turbines.y)  # 400 m lateral margin


def _expected_domain(span_x: float, span_y: float) -> tuple[int, int]:
    nx = math.ceil((UP + span_x + DOWN) / DX - 1e-9) + 1
    ny = math.ceil((2 * LAT + span_y) / DY - 1e-9) + 1
    return nx, ny


def test_floris_row_along_x_keeps_spacing_and_margins() -> None:
    result = import_layout(DATA / "floris_3turb.yaml", "paper-9ms")
    sc = result.scenario
    t, mesh, site = sc.plant.turbines, sc.plant.mesh, sc.plant.site
    np.testing.assert_allclose(t.x, [404.8, 1034.8, 1664.8], atol=1e-3)
    nx, ny = _expected_domain(1260.0, 0.0)
    assert (mesh.Nx, mesh.Ny) == (nx, ny) == (101, 23)
    # grid spacing of the base kept exactly; the row centred across the flow
    assert mesh.dx_m == pytest.approx(DX, rel=1e-9)
    assert mesh.dy_m == pytest.approx(DY, rel=1e-9)
    np.testing.assert_allclose(t.y, [mesh.Ly / 2] * 3, atol=1e-3)
    assert mesh.Lx - max(t.x) >= DOWN - 1e-6
    assert t.diameter == 126.0  # FLORIS library nrel_5MW
    assert (site.u_inf, site.turbulence_intensity, site.rho_air_kgm3) == (8.0, 0.06, 1.225)
    assert sc.name == "three_in_a_row"
    assert not any("rotated" in n for n in result.notes)


def test_floris_north_wind_is_rotated_onto_x() -> None:
    result = import_layout(DATA / "floris_north_inline.yaml", "paper-9ms")
    t = result.scenario.plant.turbines
    # wind from the north blows towards -y: (0,0) is upstream of (0,-630); (600,0) lies to the
    # flow's left (+y' = east), level with the first turbine
    np.testing.assert_allclose(t.x, [404.8, 1034.8, 404.8], atol=1e-3)
    assert t.y[1] == pytest.approx(t.y[0], abs=1e-3)
    assert t.y[2] - t.y[0] == pytest.approx(600.0, abs=1e-3)
    assert t.diameter == 150.0 and t.rated_power_W == 6e6  # inline definition
    assert any("rotated by 90°" in n for n in result.notes)


def test_rotation_matches_meteorological_convention() -> None:
    x, y = np.array([0.0, 100.0]), np.array([0.0, 0.0])
    for direction, expect_dx in ((270.0, 100.0), (90.0, -100.0)):
        xr, yr = rotate_to_flow_x(x, y, direction)
        assert xr[1] - xr[0] == pytest.approx(expect_dx, abs=1e-9)
        assert yr[1] - yr[0] == pytest.approx(0.0, abs=1e-9)
    # 225° = wind from the south-west: a turbine 100 m to the north-east is 100 m downstream
    xr, yr = rotate_to_flow_x(np.array([0.0, 100 / math.sqrt(2)]),
                              np.array([0.0, 100 / math.sqrt(2)]), 225.0)
    assert xr[1] - xr[0] == pytest.approx(100.0, abs=1e-9)
    assert yr[1] - yr[0] == pytest.approx(0.0, abs=1e-9)


def test_windio_mapping_form() -> None:
    result = import_layout(DATA / "windio_2x2.yaml", "paper-9ms")
    t, mesh, site = result.scenario.plant.turbines, result.scenario.plant.mesh, \
        result.scenario.plant.site
    np.testing.assert_allclose(t.x, [404.8, 1604.8, 404.8, 1604.8], atol=1e-3)
    assert (mesh.Nx, mesh.Ny) == _expected_domain(1200.0, 1200.0)
    np.testing.assert_allclose(np.array(t.y) - t.y[0], [0.0, 0.0, 1200.0, 1200.0], atol=1e-3)
    assert (mesh.Ly - max(t.y)) == pytest.approx(min(t.y), abs=1e-3)  # centred
    assert (t.diameter, t.rated_power_W) == (240.0, 15e6)
    assert (site.u_inf, site.turbulence_intensity) == (11.0, 0.07)


def test_windio_list_form_with_include() -> None:
    farm = read_layout(DATA / "windio_list_include.yaml")
    assert (farm.x_m, farm.y_m, farm.diameter_m) == ([0.0, 800.0], [0.0, 0.0], 130.0)
    sc = import_layout(DATA / "windio_list_include.yaml", "wfsim-9turb").scenario
    base = load_scenario("wfsim-9turb")
    assert sc.plant.turbines.x[0] == pytest.approx(min(base.plant.turbines.x))
    assert sc.plant.site.u_inf == base.plant.site.u_inf  # not in the file: the base's


def test_broken_files_are_refused_naming_the_key(tmp_path: Path) -> None:
    with pytest.raises(LayoutError, match=r"'farm.layout_x' has 3 entries but 'farm.layout_y' "
                                          r"has 2"):
        read_layout(DATA / "floris_broken.yaml")
    missing = tmp_path / "missing.yaml"
    missing.write_text("farm:\n  layout_x: [0.0]\n  turbine_type: [nrel_5MW]\n")
    with pytest.raises(LayoutError, match=r"missing key 'farm\.layout_y'"):
        read_layout(missing)
    bad_number = tmp_path / "bad.yaml"
    bad_number.write_text("farm:\n  layout_x: [0.0, abc]\n  layout_y: [0.0, 0.0]\n"
                          "  turbine_type: [nrel_5MW]\n")
    with pytest.raises(LayoutError, match=r"'farm.layout_x\[1\]' must be a finite number"):
        read_layout(bad_number)
    neither = tmp_path / "neither.yaml"
    neither.write_text("turbines: []\n")
    with pytest.raises(LayoutError, match="neither a FLORIS v4 input"):
        read_layout(neither)
    not_yaml = tmp_path / "bad_syntax.yaml"
    not_yaml.write_text("farm: [unclosed\n")
    with pytest.raises(LayoutError, match="not valid YAML"):
        read_layout(not_yaml)
    windio = tmp_path / "windio.yaml"
    windio.write_text("wind_farm:\n  layouts:\n    initial_layout: {}\n")
    with pytest.raises(LayoutError, match="missing key 'coordinates'"):
        read_layout(windio)


def test_layout_outside_the_solver_limits_is_refused_by_the_schema(tmp_path: Path) -> None:
    huge = tmp_path / "huge_rotor.yaml"
    huge.write_text("farm:\n  layout_x: [0.0]\n  layout_y: [0.0]\n  turbine_type:\n"
                    "    - {rotor_diameter: 500.0}\n")
    with pytest.raises(ScenarioError, match=r"plant.turbines.diameter: .*≤ 400"):
        import_layout(huge, "paper-9ms")


def test_cli_import_writes_a_loadable_scenario(tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "farm.toml"
    assert main(["scenarios", "import", str(DATA / "floris_north_inline.yaml"),
                 "--base", "paper-12ms", "-o", str(out)]) == 0
    assert "rotated" in capsys.readouterr().err
    sc = load_scenario(out)
    assert sc.plant.turbines.count == 3 and sc.plant.site.u_inf == 10.0
    assert sc.control == load_scenario("paper-12ms").control
    assert main(["scenarios", "import", str(DATA / "floris_broken.yaml")]) == 2
    assert "farm.layout_y" in capsys.readouterr().err
