"""The run netCDF is CF-tagged, carries turbine x/y as coordinates and a fixed-width run status
that is written at creation and overwritten in place, so the netCDF-3 header never grows."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from wfdmpc.io.timeseries import (
    STATUS_ATTR,
    STATUS_WIDTH,
    SeriesSpec,
    TimeSeriesWriter,
    read_status,
)

SPECS = [SeriesSpec("power_W", "W", "power"), SeriesSpec("farm_W", "W", "farm", per_turbine=False)]
X_M, Y_M = [400.0, 1032.0, 1664.0], [500.0, 500.0, 879.2]


def test_cf_conventions_and_turbine_coordinates(tmp_path):
    path = tmp_path / "ts.nc"
    with TimeSeriesWriter(path, SPECS, 3, x_m=X_M, y_m=Y_M) as w:
        w.append(1.0, {"power_W": np.array([1.0, 2.0, 3.0]), "farm_W": 6.0})
    with xr.open_dataset(path) as ds:
        assert ds.attrs["Conventions"].startswith("CF-")
        # x and y are coordinates of every per-turbine variable, not data variables
        assert {"x", "y"} <= set(ds["power_W"].coords)
        np.testing.assert_array_equal(ds["x"].values, X_M)
        np.testing.assert_array_equal(ds["y"].values, Y_M)
        assert ds["x"].attrs["units"] == "m" and "x" not in ds.data_vars
        np.testing.assert_array_equal(ds["turbine"].values, [1, 2, 3])  # WT1 = 1


def test_wrong_coordinate_shape_refused(tmp_path):
    with pytest.raises(ValueError, match="x_m has shape"):
        TimeSeriesWriter(tmp_path / "ts.nc", SPECS, 3, x_m=[1.0, 2.0])


def test_status_is_written_at_creation_and_rewritten_in_place(tmp_path):
    path = tmp_path / "ts.nc"
    w = TimeSeriesWriter(path, SPECS, 3, x_m=X_M, y_m=Y_M)
    for k in range(4):
        w.append(float(k + 1), {"power_W": np.full(3, k), "farm_W": 3.0 * k})
    with xr.open_dataset(path) as ds:  # a reader during the run sees "running"
        assert read_status(ds.attrs) == "running" and len(ds.attrs[STATUS_ATTR]) == STATUS_WIDTH
    before = path.read_bytes()
    w.close("interrupted")
    after = path.read_bytes()
    # same size, and the only bytes that changed are inside the status string: the header did
    # not grow and no record moved
    assert len(after) == len(before)
    changed = np.flatnonzero(np.frombuffer(before, np.uint8) != np.frombuffer(after, np.uint8))
    start = before.index(b"running".ljust(STATUS_WIDTH))
    assert changed.size and changed.min() >= start and changed.max() < start + STATUS_WIDTH
    with xr.open_dataset(path) as ds:
        assert read_status(ds.attrs) == "interrupted"
        np.testing.assert_array_equal(ds["power_W"].values[3], [3, 3, 3])


def test_status_longer_than_the_width_refused(tmp_path):
    with TimeSeriesWriter(tmp_path / "ts.nc", SPECS, 3) as w, pytest.raises(ValueError):
        w.set_status("x" * (STATUS_WIDTH + 1))
