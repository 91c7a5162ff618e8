"""A measured inflow speed series from CSV (time_s, u_mps) replaces the constant u_inf."""

from __future__ import annotations

import re

import numpy as np
import pytest

from plant.farm import WindFarm
from wfdmpc.config import ScenarioError, load_scenario
from wfdmpc.signals.csv_series import SignalFileError


def _plant(tmp_path, rows: str | None, **sets):
    sets = {"plant.time.spinup_s": 0.0, **sets}
    if rows is not None:
        path = tmp_path / "inflow.csv"
        path.write_text(rows)
        sets["plant.site.inflow_source"] = str(path)
    return load_scenario("wfsim-9turb").with_overrides(sets).plant


def test_the_inflow_follows_the_measured_series_between_samples(tmp_path):
    farm = WindFarm(_plant(tmp_path, "time_s,u_mps\n0,8\n4,10\n10,10\n"))
    seen = [farm.step_ct(2.0).u_inflow_mps for _ in range(6)]  # inflow at t = 1 … 6 s
    assert seen == pytest.approx([8.5, 9.0, 9.5, 10.0, 10.0, 10.0], abs=1e-12)


def test_turbulence_rides_on_the_measured_mean_scaled_with_it(tmp_path):
    turb = {"plant.site.turbulence_intensity": 0.1, "plant.site.turbulence_seed": 5}
    const = WindFarm(_plant(tmp_path, None, **turb))  # u_inf = 12.0214
    meas = WindFarm(_plant(tmp_path, "time_s,u_mps\n0,6\n100,6\n", **turb))
    for _ in range(5):
        const.step_ct(2.0)
        meas.step_ct(2.0)
        # same seeded field z: u = u_mean (1 + TI z) in both, so the ratio is u_mean's
        np.testing.assert_allclose(meas.flow.u[1], const.flow.u[1] * 6.0 / 12.0214, rtol=1e-12)
        assert np.std(meas.flow.u[1, 1:-1]) > 0.0


def test_power_scales_with_the_cube_of_the_measured_wind(tmp_path):
    """The 2-D model with mixing length is velocity-scale invariant (every term is quadratic in
    velocity): a farm at C'_T fixed, fed 10 m/s from the file, makes (10/8)³ the power of the
    same farm at 8 m/s once the new inflow has passed the first row."""
    slow = WindFarm(_plant(tmp_path, None, **{"plant.site.u_inf": 8.0}))
    fast = WindFarm(_plant(tmp_path, "time_s,u_mps\n0,10\n200,10\n",
                           **{"plant.site.u_inf": 8.0}))
    for _ in range(120):
        a, b = slow.step_ct(1.5), fast.step_ct(1.5)
    first_row = [0, 1, 2]
    ratio = b.power_W[first_row] / a.power_W[first_row]
    np.testing.assert_allclose(ratio, (10.0 / 8.0) ** 3, rtol=0.03)


def test_spin_up_holds_the_first_value(tmp_path):
    farm = WindFarm(_plant(tmp_path, "time_s,u_mps\n0,9\n5,11\n",
                           **{"plant.time.spinup_s": 3.0}))
    before = [farm.step_ct(2.0).u_inflow_mps for _ in range(3)]  # spin-up: plant t = 1..3 s
    after = farm.step_ct(2.0).u_inflow_mps  # controlled t = 1 s
    assert before == pytest.approx([9.0] * 3) and after == pytest.approx(9.4)


@pytest.mark.parametrize(("rows", "needle"), [
    ("time_s,speed\n0,8\n", "header must be 'time_s,u_mps'"),
    ("time_s,u_mps\n0,8\n1,-2\n", "u_mps = -2 is outside the allowed range [0, 40]"),
    ("time_s,u_mps\n0,8\n1,55\n", "outside the allowed range"),
    ("time_s,u_mps\n2,8\n9,8\n", "starts at 2 s but the run starts at 0 s"),
    ("time_s,u_mps\n0,8\n", "at least 2 samples"),
    ("time_s,u_mps\n0,8\n0,9\n", "strictly increasing"),
])
def test_bad_inflow_files_are_refused_by_line(tmp_path, rows, needle):
    with pytest.raises(SignalFileError, match=re.escape(needle)) as err:
        WindFarm(_plant(tmp_path, rows))
    assert "inflow.csv" in str(err.value)


def test_a_run_past_the_end_of_the_file_is_refused(tmp_path):
    farm = WindFarm(_plant(tmp_path, "time_s,u_mps\n0,8\n2,8\n"))
    farm.step_ct(2.0)
    farm.step_ct(2.0)
    with pytest.raises(SignalFileError, match="ends at 2 s but the run reached 3 s"):
        farm.step_ct(2.0)


def test_the_source_must_be_constant_or_a_csv_path():
    with pytest.raises(ScenarioError, match="inflow_source"):
        load_scenario("wfsim-9turb").with_overrides({"plant.site.inflow_source": "wind.txt"})
