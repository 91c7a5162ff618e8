"""The sweep: the paper's grid, a tiny real sweep that runs in parallel, resumes without redoing
finished runs, redoes exactly a broken one, and normalises dF and eF by its w = 0 run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from wfdmpc.cli import main
from wfdmpc.sweep import FinishedRun, GridPoint, paper_grid, sweep_records
from wfdmpc.sweep.grid import format_weight

TINY = ["wfsim-9turb", "--duration", "20", "--set", "plant.time.spinup_s=100", "--jobs", "2",
        "--quiet"]


def test_paper_grid_has_the_eight_distinct_points() -> None:
    grid = paper_grid()
    assert len(grid) == len(set(grid)) == 8
    assert {(p.w, p.s) for p in grid if p.in_w_series} == {(0.0, 1.0), (1e2, 1.0), (1e3, 1.0),
                                                           (1e4, 1.0)}
    assert {p.s for p in grid if p.in_s_series} == {1.0, 0.75, 0.5, 0.25, 0.0}
    assert [p.name for p in grid][:4] == ["w0_s1", "w1e2_s1", "w1e3_s1", "w1e4_s1"]
    assert GridPoint(1e3, 0.75).name == "w1e3_s0.75"
    assert [format_weight(w) for w in (0.0, 100.0, 2500.0, 5.0)] == ["0", "1e2", "2.5e3", "5"]


def _run(scenario: str, w: float, s: float, dF: float, eF: float) -> FinishedRun:
    return FinishedRun(scenario, 9.0, w, s, "centralized", f"{scenario}/w{w}_s{s}",
                       {"dF_N": dF, "eF_N": eF, "rms_tracking_error_W": 1.0, "del_m4_N": 2.0})


def test_records_are_normalised_per_scenario_by_its_w0_run() -> None:
    runs = [_run("a", 1e3, 1.0, 30.0, 12.0), _run("a", 0.0, 1.0, 40.0, 16.0),
            _run("b", 0.0, 1.0, 10.0, 5.0), _run("b", 1e3, 0.5, 7.0, 1.0),
            _run("c", 1e3, 1.0, 3.0, 3.0)]
    recs = sweep_records(runs)
    assert [r["dF_norm"] for r in recs] == [0.75, 1.0, 1.0, 0.7, None]
    assert [r["eF_norm"] for r in recs] == [0.75, 1.0, 1.0, 0.2, None]


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("sweep")
    cache = root / "cache"
    mp = pytest.MonkeyPatch()
    mp.setenv("WFDMPC_CACHE", str(cache))  # inherited by the run subprocesses
    out = root / "sweep"
    try:
        assert main(["sweep", *TINY, "--out", str(out)]) == 0
    finally:
        mp.undo()
    return out, cache


def _dF_eF(thrust_N: np.ndarray) -> tuple[float, float]:
    """Paper eqs. 14-15 written out independently of wfdmpc.metrics."""
    dF = np.sqrt(np.mean(np.diff(thrust_N, axis=0) ** 2, axis=0)).sum()
    dev = thrust_N - thrust_N.mean(axis=1, keepdims=True)
    eF = np.sqrt(np.mean(dev**2, axis=0)).sum()
    return float(dF), float(eF)


def test_tiny_sweep_writes_runs_and_normalised_records(tiny_sweep: tuple[Path, Path]) -> None:
    import netCDF4

    out, cache = tiny_sweep
    records = json.loads((out / "sweep.json").read_text())
    assert len(records) == 8
    for key in ("u_inf", "w", "s", "mode", "rms_tracking_error_W", "dF_N", "eF_N", "dF_norm",
                "eF_norm", "del_m4_N", "scenario", "run_dir", "wall_s"):
        assert all(key in r for r in records), key
    base = next(r for r in records if r["w"] == 0)
    assert base["dF_norm"] == 1.0 and base["eF_norm"] == 1.0
    for r in records:
        assert r["dF_norm"] == pytest.approx(r["dF_N"] / base["dF_N"], rel=1e-12)
        assert r["eF_norm"] == pytest.approx(r["eF_N"] / base["eF_N"], rel=1e-12)
        run_dir = out / r["run_dir"]
        assert run_dir == out / "wfsim-9turb" / GridPoint(r["w"], r["s"]).name
        assert (run_dir / "scenario.toml").exists()
        with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
            thrust = np.array(ds["thrust_N"][:])
        assert thrust.shape == (20, 9)
        dF, eF = _dF_eF(thrust)
        assert r["dF_N"] == pytest.approx(dF, rel=1e-9)
        assert r["eF_N"] == pytest.approx(eF, rel=1e-9)
    # the w and s of each run reached its controller
    for r in records:
        summary = json.loads((out / r["run_dir"] / "summary.json").read_text())
        assert (summary["w"], summary["s"], summary["status"]) == (r["w"], r["s"], "complete")
    # load equalisation: at w = 1e3 lowering s from 1 to 0 lowers eF
    s_series = sorted((r for r in records if r["w"] == 1e3), key=lambda r: -r["s"])
    assert s_series[-1]["eF_N"] < s_series[0]["eF_N"]
    # one plant configuration -> one spin-up cache file, shared by the 8 runs
    assert len(list(cache.glob("plant-spinup-*.npz"))) == 1


def test_sweep_resumes_and_redoes_only_unfinished_runs(tiny_sweep: tuple[Path, Path],
                                                       capsys: pytest.CaptureFixture,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    out, cache = tiny_sweep
    monkeypatch.setenv("WFDMPC_CACHE", str(cache))
    summaries = sorted(out.glob("wfsim-9turb/*/summary.json"))
    assert len(summaries) == 8
    before = {p: p.stat().st_mtime_ns for p in summaries}
    capsys.readouterr()
    assert main(["sweep", *TINY, "--out", str(out)]) == 0
    assert "0 run now, 8 already complete" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in summaries} == before
    # a run that did not complete is redone, and only that one
    broken = out / "wfsim-9turb" / "w1e4_s1" / "summary.json"
    data = json.loads(broken.read_text())
    broken.write_text(json.dumps({**data, "status": "failed"}))
    before[broken] = broken.stat().st_mtime_ns
    assert main(["sweep", *TINY, "--out", str(out)]) == 0
    assert "1 run now, 7 already complete" in capsys.readouterr().out
    after = {p: p.stat().st_mtime_ns for p in summaries}
    assert [p for p in summaries if after[p] != before[p]] == [broken]
    assert json.loads(broken.read_text())["status"] == "complete"


def test_changed_scenario_is_not_taken_as_finished(tiny_sweep: tuple[Path, Path]) -> None:
    from wfdmpc.config import load_scenario, with_overrides
    from wfdmpc.sweep import is_finished, plan_sweep

    out, _ = tiny_sweep
    base = with_overrides(load_scenario("wfsim-9turb"),
                          ["run.duration_s=20.0", "plant.time.spinup_s=100.0"])
    assert all(is_finished(r) for r in plan_sweep([base], out, paper_grid()))
    changed = with_overrides(base, ["control.horizon=8"])
    assert not any(is_finished(r) for r in plan_sweep([changed], out, paper_grid()))


def test_distributed_mode_is_passed_to_the_runs_or_refused_clearly(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from wfdmpc.config import load_scenario, with_overrides
    from wfdmpc.sweep import plan_sweep
    from wfdmpc.sweep.runner import SweepError, check_mode_available

    base = with_overrides(load_scenario("wfsim-9turb"), ['control.mode="distributed"'])
    runs = plan_sweep([base], tmp_path, paper_grid())
    assert {r.mode for r in runs} == {"distributed"}
    assert all(r.scenario.control.w == r.point.w and r.scenario.control.s == r.point.s
               for r in runs)
    try:
        from wfdmpc.launch import run_distributed  # noqa: F401
    except ImportError:
        with pytest.raises(SweepError, match="run_distributed"):
            check_mode_available("distributed")
        assert main(["sweep", *TINY, "--mode", "distributed", "--out", str(tmp_path / "d")]) == 2
        assert "run_distributed" in capsys.readouterr().err
        assert not (tmp_path / "d" / "wfsim-9turb").exists()  # nothing started
    else:
        check_mode_available("distributed")  # available in this tree: accepted
