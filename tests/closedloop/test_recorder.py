"""The run recorder: one summary with provenance and status, refreshed as the run goes."""

from __future__ import annotations

import json
import os
import signal
import socket

import netCDF4
import numpy as np
import pytest

from wfdmpc import __version__
from wfdmpc.closedloop import run_closed_loop
from wfdmpc.closedloop.series import RUN_SERIES
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters
from wfdmpc.io.recorder import SUMMARY_EVERY_STEPS, RunRecorder
from wfdmpc.io.run_summary import RunSummary, read_summary

STEPS = 30


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    old = os.environ.get("WFDMPC_CACHE")
    os.environ["WFDMPC_CACHE"] = str(cache)
    yield with_overrides(load_scenario("wfsim-9turb"),
                         [f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=100.0"])
    if old is None:
        os.environ.pop("WFDMPC_CACHE", None)
    else:
        os.environ["WFDMPC_CACHE"] = old


def test_a_complete_run_records_provenance_and_metrics(scenario, tmp_path) -> None:
    seen: list[dict] = []

    def on_step(t: int) -> None:
        if t + 1 == SUMMARY_EVERY_STEPS + 1:  # the partial summary is there, as running
            seen.append(json.loads((tmp_path / "summary.json").read_text()))

    summary = run_closed_loop(scenario, tmp_path, progress=False, on_step=on_step)
    on_disk = read_summary(tmp_path)
    assert summary == on_disk.to_json_dict()
    assert on_disk.status == "complete" and on_disk.steps == STEPS
    assert on_disk.wfdmpc_version == __version__ and on_disk.pid == os.getpid()
    assert on_disk.host == socket.gethostname() and on_disk.command_line
    assert on_disk.started_utc is not None and on_disk.ended_utc is not None
    assert on_disk.started_utc <= on_disk.ended_utc == on_disk.heartbeat_utc
    assert on_disk.u_inf_mps == scenario.plant.site.u_inf
    assert on_disk.ct_bound_violations == 0
    assert on_disk.rms_tracking_error_W is not None and on_disk.rms_tracking_error_W > 0
    (partial,) = seen
    assert partial["status"] == "running" and partial["steps"] == SUMMARY_EVERY_STEPS
    assert partial["heartbeat_utc"] < on_disk.heartbeat_utc and "ended_utc" not in partial
    assert partial["dF_N"] > 0  # the metrics so far
    with netCDF4.Dataset(tmp_path / "timeseries.nc") as ds:
        assert ds.dimensions["time"].size == STEPS
        assert ds.getncattr("u_inf_mps") == scenario.plant.site.u_inf
    assert (tmp_path / "scenario.toml").exists()


def test_ctrl_c_and_sigterm_give_interrupted_an_error_gives_failed(scenario, tmp_path) -> None:
    def interrupt(t: int) -> None:
        if t == 4:
            raise KeyboardInterrupt

    def terminate(t: int) -> None:
        if t == 6:
            os.kill(os.getpid(), signal.SIGTERM)

    def fail(t: int) -> None:
        if t == 2:
            raise RuntimeError("boom")

    with pytest.raises(KeyboardInterrupt):
        run_closed_loop(scenario, tmp_path / "int", progress=False, on_step=interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_closed_loop(scenario, tmp_path / "term", progress=False, on_step=terminate)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handler restored
    with pytest.raises(RuntimeError):
        run_closed_loop(scenario, tmp_path / "fail", progress=False, on_step=fail)
    for name, status, steps in (("int", "interrupted", 5), ("term", "interrupted", 7),
                                ("fail", "failed", 3)):
        s = read_summary(tmp_path / name)
        assert (s.status, s.steps) == (status, steps), name
        assert s.ended_utc is not None
        with netCDF4.Dataset(tmp_path / name / "timeseries.nc") as ds:
            assert ds.dimensions["time"].size == steps  # every step before the stop is kept


def test_fewer_steps_than_planned_is_interrupted(scenario, tmp_path) -> None:
    params = qp_parameters(scenario)
    n = scenario.plant.turbines.count
    base = RunSummary(scenario="x", mode="centralized", turbines=n, steps_planned=10, h_s=1.0)
    with RunRecorder(tmp_path, RUN_SERIES, n, params, base) as rec:
        for t in range(3):
            rec.record(t + 1.0, {s.name: np.full(n, 1.0 + t) if s.per_turbine else 1.0 + t
                                 for s in RUN_SERIES})
    s = read_summary(tmp_path)
    assert (s.status, s.steps) == ("interrupted", 3)
    assert s.farm_power_mean_W == pytest.approx(2.0)
    assert params.dct_max < 1.0 and s.ct_rate_violations == 2 * n  # C'_T jumps by 1 twice
