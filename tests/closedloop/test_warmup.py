"""The paper's protocol: every (w, s) run starts from one cached, warmed-up, controlled state."""

from __future__ import annotations

import json
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from plant import cache_path
from wfdmpc.closedloop import run_closed_loop
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.closedloop.warmup_cache import caches_ready, warmup_cache_path, warmup_key
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.signals import GridReference


def _scenario(*extra: str):
    return with_overrides(load_scenario("wfsim-9turb"), [
        "plant.time.spinup_s=120.0", "run.warmup_s=30.0", "run.duration_s=8.0",
        "plant.turbines.rated_power_W=5e6", *extra])


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _series(run_dir: Path) -> dict[str, np.ndarray]:
    with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
        return {k: np.asarray(ds.variables[k][:]) for k in ("U_disk_mps", "U_est_mps")}


def test_warmup_key_ignores_w_s_and_mode_but_not_the_plant() -> None:
    base = _scenario()
    assert warmup_key(base) == warmup_key(with_overrides(base, ["w=1e4", "s=0.25"]))
    assert warmup_key(base) == warmup_key(with_overrides(base, ["mode=distributed"]))
    assert warmup_key(base) != warmup_key(with_overrides(base, ["run.warmup_s=31.0"]))
    assert warmup_key(base) != warmup_key(with_overrides(base, ["plant.site.u_inf=9.0"]))


def test_runs_start_from_the_same_warm_state(cache: Path, tmp_path: Path) -> None:
    a = _scenario("w=0.0", "s=1.0")
    b = _scenario("w=1e4", "s=0.5")
    run_closed_loop(a, tmp_path / "a", progress=False)
    path = warmup_cache_path(a)
    assert path.exists()
    stamp = path.stat().st_mtime_ns
    run_closed_loop(b, tmp_path / "b", progress=False)
    assert path.stat().st_mtime_ns == stamp  # reused, not rebuilt
    ta, tb = _series(tmp_path / "a"), _series(tmp_path / "b")
    # the first step's rotor speeds are those of the snapshot, whatever the weights
    np.testing.assert_array_equal(ta["U_disk_mps"][0], tb["U_disk_mps"][0])
    # the warm-up has taken the farm off greedy: the reference is 80 % of the available power
    start = starting_state(a)
    assert np.all(start.farm.ct_applied < 1.9)
    assert start.farm.time_s == pytest.approx(150.0)
    # the filters were restored: the first estimate already sits on the true speed
    assert np.max(np.abs(ta["U_est_mps"][0] - ta["U_disk_mps"][0])) < 0.3


def test_cached_and_fresh_warm_ups_give_the_same_run(cache: Path, tmp_path: Path) -> None:
    sc = _scenario()
    first = run_closed_loop(sc, tmp_path / "fresh", progress=False)
    again = run_closed_loop(sc, tmp_path / "cached", progress=False)
    warmup_cache_path(sc).write_bytes(b"not a zip file")  # corrupt: rebuilt, same result
    rebuilt = run_closed_loop(sc, tmp_path / "rebuilt", progress=False)
    for key in ("dF_N", "eF_N", "rms_tracking_error_W"):
        assert first[key] == again[key] == rebuilt[key]
    assert np.load(warmup_cache_path(sc)).files  # a valid file again


def test_reference_continues_from_the_warm_up() -> None:
    sc = _scenario()
    warm = GridReference.for_scenario(sc, 3e7, phase="warmup")
    run = GridReference.for_scenario(sc, 3e7)
    assert run.at(0.0).p_ref_W == warm.at(30.0).p_ref_W
    np.testing.assert_array_equal(run.horizon(2.0, 10), warm.horizon(32.0, 10))
    with pytest.raises(ValueError, match="phase"):
        GridReference.for_scenario(sc, 3e7, phase="later")


def test_summary_reports_estimate_errors_and_rejections(cache: Path, tmp_path: Path) -> None:
    run_closed_loop(_scenario(), tmp_path / "r", progress=False)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert len(summary["estimator_rejections"]) == 9
    assert summary["warmup_s"] == 30.0
    assert 0.0 < summary["u_estimate_rms_error_mps_max"] < 0.2


def test_caches_ready_says_whether_starting_state_would_only_read(cache: Path) -> None:
    """The launcher skips its own starting_state when both caches hold the scenario's keys."""
    sc = _scenario()
    assert not caches_ready(sc)  # empty cache directory
    starting_state(sc)
    assert caches_ready(sc)
    assert caches_ready(with_overrides(sc, ["w=1e4", "mode=distributed"]))  # same warm-up
    assert not caches_ready(with_overrides(sc, ["run.warmup_s=31.0"]))  # another warm-up
    assert not caches_ready(with_overrides(sc, ["plant.site.u_inf=9.0"]))  # another spin-up
    warmup_cache_path(sc).write_bytes(b"not a zip file")
    assert not caches_ready(sc)
    starting_state(sc)  # rebuilt
    assert caches_ready(sc)
    spin_up = cache_path(sc.plant)
    spin_up.unlink()
    assert not caches_ready(sc)
