"""Speeds are _mps, air density rho_air_kgm3: files written with the old names still read."""

from __future__ import annotations

import re

import netCDF4
import numpy as np
import pytest

from wfdmpc.config import ScenarioError, load_scenario, scenario_from_dict, with_overrides
from wfdmpc.config.builtin import builtin_scenario_dict
from wfdmpc.io.timeseries import SeriesSpec, TimeSeriesWriter, read_timeseries
from wfdmpc.qp.instance import QPParameters, QPStepData
from wfdmpc.qp.instance_json import InstanceError, instance_from_dict, instance_to_dict


def test_an_old_scenario_with_rho_and_speed_noise_ms_loads(tmp_path) -> None:
    data = builtin_scenario_dict("wfsim-9turb")
    del data["plant"]["site"]["rho_air_kgm3"]
    data["plant"]["site"]["rho"] = 1.1
    data.setdefault("sensors", {})["speed_noise_ms"] = 0.3
    sc = scenario_from_dict(data)
    assert sc.plant.site.rho_air_kgm3 == 1.1 and sc.sensors.speed_noise_mps == 0.3
    again = with_overrides(sc, ["plant.site.rho=1.0", "sensors.speed_noise_ms=0.1"])
    assert (again.plant.site.rho_air_kgm3, again.sensors.speed_noise_mps) == (1.0, 0.1)
    data["plant"]["site"]["rho_air_kgm3"] = 1.2
    with pytest.raises(ScenarioError, match=re.escape("'plant.site.rho' is the old name")):
        scenario_from_dict(data)


def test_the_scenario_writes_the_new_names() -> None:
    from wfdmpc.config import scenario_to_toml

    text = scenario_to_toml(load_scenario("wfsim-9turb"))
    assert "rho_air_kgm3 = 1.2" in text and "speed_noise_mps = " in text
    assert not re.search(r"^(rho|speed_noise_ms) =", text, re.MULTILINE)


def test_an_old_instance_with_rho_reads_and_both_names_are_refused() -> None:
    params, data = QPParameters(rho_air_kgm3=1.15), QPStepData(
        U_mps=np.array([8.0, 7.0]), ct_filtered=np.array([1.0, 1.2]),
        ct_prev=np.array([1.0, 1.2]), p_ref_W=np.full(QPParameters().horizon, 3e6))
    new = instance_to_dict(params, data)
    assert "rho_air_kgm3" in new and "rho" not in new
    old = {("rho" if k == "rho_air_kgm3" else k): v for k, v in new.items()}
    p_old, _ = instance_from_dict(old)
    assert p_old == params and p_old.kappa_F == pytest.approx(params.kappa_F)
    with pytest.raises(InstanceError, match="old name"):
        instance_from_dict({**new, "rho": 1.2})


def test_an_old_time_series_reads_under_the_new_names(tmp_path) -> None:
    old = [SeriesSpec("U_disk_ms", "m/s", "old name"), SeriesSpec("power_W", "W", "power"),
           SeriesSpec("u_inflow_ms", "m/s", "old name", per_turbine=False)]
    w = TimeSeriesWriter(tmp_path / "timeseries.nc", old, 2, attrs={"u_inf_ms": 8.0})
    w.append(1.0, {"U_disk_ms": np.array([7.5, 6.0]), "power_W": np.array([1e6, 2e6]),
                   "u_inflow_ms": 8.0})
    w.close()
    series = read_timeseries(tmp_path / "timeseries.nc")
    assert set(series) >= {"U_disk_mps", "power_W", "u_inflow_mps", "time"}
    np.testing.assert_array_equal(series["U_disk_mps"], [[7.5, 6.0]])
    with netCDF4.Dataset(tmp_path / "timeseries.nc") as ds:
        assert "U_disk_ms" in ds.variables  # the file itself is not rewritten
