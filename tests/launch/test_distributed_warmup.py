"""The paper's protocol in a distributed run: the plant, the reference role and every agent
start from the same warmed-up snapshot as the centralized run (each agent its own filter)."""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest

from wfdmpc.closedloop import run_closed_loop
from wfdmpc.config import load_scenario, with_overrides

STEPS = 6


def test_distributed_run_starts_from_the_warm_up(tmp_path, monkeypatch):
    from wfdmpc.launch import run_distributed

    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))
    sc = with_overrides(load_scenario("wfsim-9turb"), [
        f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=120.0", "run.warmup_s=30.0"])
    cent = run_closed_loop(sc, tmp_path / "centralized", progress=False)
    dist = run_distributed(sc, tmp_path / "distributed", progress=False)
    assert dist["status"] == "complete" and dist["steps"] == STEPS
    assert dist["available_power_W"] == cent["available_power_W"]
    with netCDF4.Dataset(tmp_path / "centralized" / "timeseries.nc") as a, \
            netCDF4.Dataset(tmp_path / "distributed" / "timeseries.nc") as b:
        # same restored flow, sensors and filters: the same first step, to the ADMM tolerance
        np.testing.assert_array_equal(a["U_disk_mps"][0], b["U_disk_mps"][0])
        np.testing.assert_allclose(a["ct_command"][:], b["ct_command"][:], atol=2e-3)
        np.testing.assert_array_equal(a["p_ref_W"][:], b["p_ref_W"][:])
    for key in ("rms_tracking_error_W", "dF_N", "eF_N"):
        assert dist[key] == pytest.approx(cent[key], rel=1e-2), key
