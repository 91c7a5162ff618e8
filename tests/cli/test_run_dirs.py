"""Nothing is lost: an --out holding results is refused unless --force (which clears the old
results and report first), and without --out every run gets its own new directory."""

from __future__ import annotations

import json
import os
from datetime import UTC, datetime

import pytest

from wfdmpc.cli import main
from wfdmpc.io.rundir import LATEST_LINK, new_run_dir

RUN = ["run", "wfsim-9turb", "--duration", "3", "--quiet"]


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def test_out_with_results_is_refused_and_left_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert main([*RUN, "--set", "w=0.0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: holds the results of an earlier run" in err and "--force" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_force_clears_the_old_results_and_report_first(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    (out / "report").mkdir()
    (out / "report" / "report.md").write_text("describes the old run")
    (out / "my-notes.txt").write_text("a person's file, not a result")
    assert main([*RUN, "--set", "w=0.0", "--out", str(out), "--force"]) == 0
    assert not (out / "report").exists()  # a stale report never survives new numbers
    assert (out / "my-notes.txt").exists()
    assert json.loads((out / "summary.json").read_text())["w"] == 0.0


def test_without_out_every_run_gets_a_new_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(RUN) == 0
    assert main([*RUN, "--set", "w=0.0"]) == 0
    runs = sorted(p for p in (tmp_path / "runs").iterdir() if not p.is_symlink())
    assert len(runs) == 2 and all(p.name.startswith("wfsim-9turb-centralized-") for p in runs)
    summaries = [json.loads((p / "summary.json").read_text()) for p in runs]
    assert sorted(s["w"] for s in summaries) == [0.0, 1e3]  # the first run is still there
    latest = tmp_path / "runs" / LATEST_LINK
    assert latest.is_symlink() and not os.path.isabs(os.readlink(latest))
    assert json.loads((latest / "summary.json").read_text())["w"] == 0.0


def test_same_second_gets_a_suffix(tmp_path):
    now = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC)
    a, b = new_run_dir(tmp_path, "x", now), new_run_dir(tmp_path, "x", now)
    assert (a.name, b.name) == ("x-20260102T030405Z", "x-20260102T030405Z-2")
    assert (tmp_path / LATEST_LINK).resolve() == b.resolve()


def test_compare_and_launch_refuse_an_out_with_results(tmp_path, capsys):
    out = tmp_path / "cmp"
    (out / "distributed").mkdir(parents=True)
    (out / "distributed" / "summary.json").write_text("{}")
    assert main(["compare", "wfsim-9turb", "--duration", "2", "--out", str(out)]) == 2
    assert "distributed/summary.json" in capsys.readouterr().err
    launch = tmp_path / "launch.toml"
    (tmp_path / "l").mkdir()
    (tmp_path / "l" / "timeseries.nc").write_bytes(b"")
    launch.write_text(f'scenario = "wfsim-9turb"\nout = "{tmp_path / "l"}"\nduration_s = 2.0\n')
    assert main(["launch", str(launch)]) == 2
    assert "holds the results of an earlier run (timeseries.nc)" in capsys.readouterr().err
