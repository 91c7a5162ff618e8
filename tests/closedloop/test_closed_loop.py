"""The closed loop in one process, through ``run_closed_loop`` and the files it writes.

Real plant (WFSim's 9-turbine case, 200 s spin-up, cached per module), real controllers and
observers. What is checked: the step order (the setpoints computed from record t−1 are applied in
the step that produces record t, stamped at its end), the record against an independent replay
of the plant, the summary's bookkeeping against the paper's formulas on the recorded series, the
partial summary during a run, the files of a failed and of a SIGKILLed run, and centralized MPC
against proportional dispatch.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from plant import spun_up_farm, spun_up_with_available_power
from wfdmpc.closedloop import run_closed_loop
from wfdmpc.config import Scenario, load_scenario, scenario_to_toml, with_overrides
from wfdmpc.signals import GridReference

SPINUP = "plant.time.spinup_s=200.0"  # wakes have crossed the 1.3 km farm at 12 m/s


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """One spin-up cache for the module (restored environment afterwards)."""
    path = tmp_path_factory.mktemp("closedloop-cache")
    with pytest.MonkeyPatch.context() as env:
        env.setenv("WFDMPC_CACHE", str(path))
        yield path


def scenario(steps: int, *extra: str) -> Scenario:
    return with_overrides(load_scenario("wfsim-9turb"),
                          [f"run.duration_s={float(steps)}", SPINUP, *extra])


def open_series(run_dir: Path) -> dict[str, np.ndarray]:
    with xr.open_dataset(run_dir / "timeseries.nc") as ds:
        return {name: ds[name].values.copy() for name in ds.variables}


def read_summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


@pytest.fixture(scope="module")
def exact_run(cache: Path, tmp_path_factory: pytest.TempPathFactory):
    """Noise-free sensors and the raw-reading observer: every step can be traced by hand."""
    sc = scenario(12, "control.observer=measured", "sensors.power_noise_rel=0.0",
                  "sensors.thrust_noise_rel=0.0", "sensors.speed_noise_mps=0.0")
    out = tmp_path_factory.mktemp("exact")
    summary = run_closed_loop(sc, out, progress=False)
    return sc, summary, open_series(out), out


def test_records_are_stamped_at_the_end_of_their_step(exact_run) -> None:
    sc, summary, ts, _ = exact_run
    h = sc.plant.time.h
    assert summary["status"] == "complete" and summary["steps"] == 12
    np.testing.assert_allclose(ts["time"], h * np.arange(1, 13))
    # the reference each record is judged against is P_ref at that record's time, t0 + h
    _, available_W = spun_up_with_available_power(sc.plant)
    assert summary["available_power_W"] == pytest.approx(available_W, rel=1e-12)
    reference = GridReference.for_scenario(sc, available_W)
    at_end = [reference.at(t).p_ref_W for t in ts["time"]]
    at_start = [reference.at(t - h).p_ref_W for t in ts["time"]]
    np.testing.assert_allclose(ts["p_ref_W"], at_end, rtol=1e-12)
    assert np.max(np.abs(np.asarray(at_start) - at_end)) > 1e4  # the check can tell them apart


def test_setpoints_act_in_the_step_that_produces_the_next_record(exact_run) -> None:
    """Replay: a fresh spun-up plant fed the recorded setpoints reproduces every record exactly,
    and the controller at step t saw the rotor speeds of record t−1."""
    sc, _, ts, _ = exact_run
    farm = spun_up_farm(sc.plant)
    first = farm.measure()
    plant_command = []
    for t in range(ts["time"].size):
        m = farm.step_power(ts["power_setpoint_W"][t])
        np.testing.assert_array_equal(ts["power_W"][t], m.power_W)
        np.testing.assert_array_equal(ts["thrust_N"][t], m.thrust_N)
        np.testing.assert_array_equal(ts["ct_applied"][t], m.ct_applied)
        np.testing.assert_array_equal(ts["U_disk_mps"][t], m.U_disk_mps)
        assert ts["u_inflow_mps"][t] == m.u_inflow_mps
        plant_command.append(m.ct_command)
    # the observer (raw readings, no noise) passes the last record's rotor speed to the controller
    np.testing.assert_array_equal(ts["U_est_mps"][0], first.U_disk_mps)
    np.testing.assert_array_equal(ts["U_est_mps"][1:], ts["U_disk_mps"][:-1])
    # setpoint P* = κ_P U_est³ c(0); the turbine turns it back into C'_T with the rotor speed it
    # sees during the step: c(0) (U_est / U_disk)³, clipped to its C'_T range (no rated cap here)
    t = sc.plant.turbines
    unclipped = ts["ct_command"] * (ts["U_est_mps"] / ts["U_disk_mps"]) ** 3
    np.testing.assert_allclose(plant_command, np.clip(unclipped, t.ct_min, t.ct_max), rtol=1e-9)
    inside = (unclipped > t.ct_min) & (unclipped < t.ct_max)
    assert inside.mean() > 0.5  # mostly not at a bound: the check has teeth
    assert np.max(np.abs(unclipped[inside] / ts["ct_command"][inside] - 1)) > 1e-4  # U changed


def test_summary_is_the_papers_metrics_of_the_recorded_series(exact_run) -> None:
    sc, summary, ts, _ = exact_run
    P, F, ref = ts["power_W"], ts["thrust_N"], ts["p_ref_W"]
    np.testing.assert_allclose(ts["farm_power_W"], P.sum(axis=1), rtol=1e-12)
    assert summary["farm_power_mean_W"] == pytest.approx(float(np.mean(P.sum(axis=1))), rel=1e-12)
    assert summary["p_ref_mean_W"] == pytest.approx(float(np.mean(ref)), rel=1e-12)
    rms = np.sqrt(np.mean((ref - P.sum(axis=1)) ** 2))
    assert summary["rms_tracking_error_W"] == pytest.approx(rms, rel=1e-9)
    dF_i = np.sqrt(np.mean(np.diff(F, axis=0) ** 2, axis=0))  # paper eq. 14
    eF_i = np.sqrt(np.mean((F - F.mean(axis=1, keepdims=True)) ** 2, axis=0))  # paper eq. 15
    assert summary["dF_N"] == pytest.approx(dF_i.sum(), rel=1e-9)
    assert summary["eF_N"] == pytest.approx(eF_i.sum(), rel=1e-9)
    np.testing.assert_allclose(summary["eF_i_N"], eF_i, rtol=1e-9)
    c = ts["ct_command"]
    t = sc.plant.turbines
    assert np.all((c >= t.ct_min - 1e-9) & (c <= t.ct_max + 1e-9))
    assert np.max(np.abs(np.diff(c, axis=0))) <= sc.control.dct_max + 1e-9
    assert summary["ct_bound_violations"] == 0 and summary["ct_rate_violations"] == 0
    # the run directory says exactly what ran
    assert load_scenario(exact_run[3] / "scenario.toml") == sc


def test_partial_summary_during_the_run(cache: Path, tmp_path: Path) -> None:
    steps = 60
    sc = scenario(steps)
    seen: list[tuple[int, dict, int]] = []

    def peek(t: int) -> None:  # called after step t's record is on disk
        with xr.open_dataset(tmp_path / "timeseries.nc") as ds:
            rows = ds.sizes["time"]
        seen.append((t, read_summary(tmp_path), rows))

    final = run_closed_loop(sc, tmp_path, progress=False, on_step=peek)
    assert [t for t, _, _ in seen] == list(range(steps))
    assert all(rows == t + 1 for t, _, rows in seen)  # every record is readable at once
    assert all(s["status"] == "running" and s["steps"] <= t + 1 for t, s, _ in seen)
    partial = [(t, s) for t, s, _ in seen if s["steps"] >= 2]
    assert partial, "no partial summary with metrics before the end"
    _, s = partial[0]
    ts = open_series(tmp_path)
    k = s["steps"]
    assert s["farm_power_mean_W"] == pytest.approx(float(np.mean(ts["farm_power_W"][:k])),
                                                   rel=1e-12)
    assert s["rms_tracking_error_W"] == pytest.approx(
        float(np.sqrt(np.mean((ts["p_ref_W"][:k] - ts["farm_power_W"][:k]) ** 2))), rel=1e-9)
    assert final["status"] == "complete" and final["steps"] == steps
    assert read_summary(tmp_path) == json.loads(json.dumps(final))


def test_a_failing_run_says_so_and_keeps_its_records(cache: Path, tmp_path: Path) -> None:
    def fail(t: int) -> None:
        if t == 4:
            raise RuntimeError("operator abort")

    with pytest.raises(RuntimeError, match="operator abort"):
        run_closed_loop(scenario(30), tmp_path, progress=False, on_step=fail)
    s = read_summary(tmp_path)
    assert s["status"] == "failed" and s["steps"] == 5
    ts = open_series(tmp_path)
    assert ts["time"].size == 5 and np.all(np.isfinite(ts["power_W"]))
    assert s["farm_power_mean_W"] == pytest.approx(float(np.mean(ts["farm_power_W"])), rel=1e-12)


def test_a_killed_run_leaves_readable_files(cache: Path, tmp_path: Path) -> None:
    """SIGKILL in the middle of a run: the time series reads up to the last step, the partial
    summary says running and agrees with the records, the scenario file loads."""
    steps = 400
    sc = scenario(steps)
    run_closed_loop(scenario(2), tmp_path / "warm", progress=False)  # spin-up cached here
    (tmp_path / "sc.toml").write_text(scenario_to_toml(sc))
    script = textwrap.dedent(f"""
        from pathlib import Path
        from wfdmpc.closedloop import run_closed_loop
        from wfdmpc.config import load_scenario
        run_closed_loop(load_scenario({str(tmp_path / "sc.toml")!r}),
                        Path({str(tmp_path / "run")!r}), progress=False)
    """)
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-c", script], env={**os.environ})
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                if read_summary(run)["steps"] >= 2:
                    break
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                pass
            time.sleep(0.05)
        else:
            pytest.fail(f"no partial summary (exit code {proc.poll()})")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    s = read_summary(run)
    assert s["status"] == "running" and 2 <= s["steps"] < steps
    ts = open_series(run)
    rows = ts["time"].size
    assert s["steps"] <= rows < steps
    np.testing.assert_allclose(ts["time"], sc.plant.time.h * np.arange(1, rows + 1))
    assert np.all(np.isfinite(ts["power_W"])) and np.all(np.isfinite(ts["ct_command"]))
    k = s["steps"]
    assert s["farm_power_mean_W"] == pytest.approx(float(np.mean(ts["farm_power_W"][:k])),
                                                   rel=1e-12)
    assert load_scenario(run / "scenario.toml") == sc


def test_centralized_mpc_equalises_loads_better_than_proportional(cache: Path,
                                                                  tmp_path: Path) -> None:
    """Same plant, reference and sensors; w = 10³, s = 0.5. Proportional dispatch splits P_ref by
    available power, so the waked rows carry less thrust; the MPC's equalisation term evens the
    thrusts out and its preview tracks the reference better (measured, 60 s: eF 1.10 vs 1.80 MN,
    RMS tracking 1.11 vs 1.74 MW)."""
    sc = scenario(60)
    cent = run_closed_loop(sc, tmp_path / "c", mode="centralized", progress=False)
    prop = run_closed_loop(sc, tmp_path / "p", mode="proportional", progress=False)
    for s in (cent, prop):
        assert s["status"] == "complete" and s["steps"] == 60
        assert s["ct_bound_violations"] == 0 and s["ct_rate_violations"] == 0
        assert s["p_ref_mean_W"] == pytest.approx(cent["p_ref_mean_W"], rel=1e-12)
        # both follow the reference on average (the first seconds ramp down from greedy C'_T)
        assert s["farm_power_mean_W"] == pytest.approx(s["p_ref_mean_W"], rel=0.08)
    assert cent["mode"] == "centralized" and prop["mode"] == "proportional"
    assert cent["eF_N"] < 0.8 * prop["eF_N"]
    assert cent["rms_tracking_error_W"] < prop["rms_tracking_error_W"]
    # the records differ only in the controller: the same reference at the same times
    tc, tp = open_series(tmp_path / "c"), open_series(tmp_path / "p")
    np.testing.assert_array_equal(tc["p_ref_W"], tp["p_ref_W"])
    np.testing.assert_array_equal(tc["time"], tp["time"])
