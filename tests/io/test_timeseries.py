"""The run time series survives a SIGKILL of its writer: readable up to the last appended step."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import xarray as xr

from wfdmpc.io.summary import write_json_atomic
from wfdmpc.io.timeseries import SeriesSpec, TimeSeriesWriter

SPECS = [SeriesSpec("power_W", "W", "power"), SeriesSpec("farm_W", "W", "farm", per_turbine=False)]


def test_round_trip_through_xarray(tmp_path):
    path = tmp_path / "ts.nc"
    with TimeSeriesWriter(path, SPECS, 3, attrs={"scenario": "x", "w": 1e3}) as w:
        for k in range(5):
            w.append(float(k + 1), {"power_W": np.arange(3) + k, "farm_W": 3.0 * k + 3})
    ds = xr.open_dataset(path)
    assert ds.sizes == {"time": 5, "turbine": 3}
    np.testing.assert_allclose(ds["power_W"].values[4], [4, 5, 6])
    np.testing.assert_allclose(ds["time"].values, [1, 2, 3, 4, 5])
    assert ds["power_W"].attrs["units"] == "W" and ds.attrs["scenario"] == "x"
    ds.close()


def test_missing_or_unknown_series_refused(tmp_path):
    with TimeSeriesWriter(tmp_path / "ts.nc", SPECS, 2) as w:
        with pytest.raises(KeyError, match="misses"):
            w.append(1.0, {"power_W": np.zeros(2)})
        with pytest.raises(KeyError, match="unknown"):
            w.append(1.0, {"power_W": np.zeros(2), "farm_W": 0.0, "extra": 1.0})


def test_killed_writer_leaves_readable_file(tmp_path):
    path = tmp_path / "ts.nc"
    progress = tmp_path / "progress.txt"
    script = textwrap.dedent(f"""
        import numpy as np, os, time
        from wfdmpc.io.timeseries import SeriesSpec, TimeSeriesWriter
        specs = [SeriesSpec("power_W", "W", "p"), SeriesSpec("farm_W", "W", "f", per_turbine=False)]
        w = TimeSeriesWriter({str(path)!r}, specs, 64)
        k = 0
        while True:
            w.append(float(k), {{"power_W": np.full(64, float(k)), "farm_W": 64.0 * k}})
            k += 1
            open({str(progress)!r} + ".tmp", "w").write(str(k))
            os.replace({str(progress)!r} + ".tmp", {str(progress)!r})  # never seen half-written
            time.sleep(0.002)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if progress.exists() and int(progress.read_text()) >= 50:
                break
            time.sleep(0.05)
        else:
            pytest.fail("writer did not start")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    done = int(progress.read_text())
    ds = xr.open_dataset(path)
    n = ds.sizes["time"]
    # every record that was reported complete is there (at most the one in flight is extra)
    assert done <= n <= done + 1
    values = ds["power_W"].values
    np.testing.assert_array_equal(values[:done, 0], np.arange(done))
    ds.close()


def test_atomic_json_replaces_nan_by_null(tmp_path):
    path = tmp_path / "s.json"
    write_json_atomic(path, {"a": float("nan"), "b": np.float64(2.5), "c": np.arange(2)})
    assert json.loads(path.read_text()) == {"a": None, "b": 2.5, "c": [0, 1]}
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]
