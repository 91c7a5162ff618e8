"""Reports from real runs: every figure file is made, report.md links them relatively,
report.html embeds them; the paper table's numbers follow from the records; the committed
scenario reference is what the generator writes."""

from __future__ import annotations

import base64
import json
import re
import shutil
from pathlib import Path

import pytest

from wfdmpc.cli import main
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.metrics.compare_table import compare_table
from wfdmpc.report import ReportError, build_report
from wfdmpc.report.paper_table import load_equalisation_rows, write_paper_table
from wfdmpc.sweep import GridPoint, plan_sweep, run_sweep

REPO = Path(__file__).resolve().parents[2]
# w-series {0, 1e3} at s = 1 and s-series {1, 0.5} at w = 1e3: every figure kind, 3 runs
GRID = [GridPoint(0.0, 1.0), GridPoint(1e3, 1.0), GridPoint(1e3, 0.5)]
SWEEP_FIGURES = ["flow", "signals", "tracking", "loads-normalised", "turbines-w", "turbines-s",
                 "del"]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("report")
    mp = pytest.MonkeyPatch()
    mp.setenv("WFDMPC_CACHE", str(root / "cache"))
    base = with_overrides(load_scenario("wfsim-9turb"),
                          ["run.duration_s=20.0", "plant.time.spinup_s=100.0"])
    out = root / "sweep"
    try:
        result = run_sweep(plan_sweep([base], out, GRID), out, jobs=2, progress=False,
                           meta={"command": "wfdmpc sweep wfsim-9turb --duration 20"})
        assert result.failed == [] and len(result.records) == 3
        yield out
    finally:
        mp.undo()


def _check_report(result, report_dir: Path, expected: list[str]) -> None:
    names = sorted(p.name for p in result.figures)
    assert names == sorted(f"{e}.png" for e in expected)
    md = result.markdown.read_text()
    html = result.html.read_text()
    for fig in result.figures:
        data = fig.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000  # a real picture
        rel = fig.relative_to(report_dir).as_posix()
        assert f"]({rel})" in md  # relative link ...
        assert (report_dir / rel).exists()  # ... that resolves from report.md
        assert base64.b64encode(data).decode() in html  # embedded, self-contained
    assert "src=\"figures/" not in html and html.count("data:image/png;base64,") == len(names)


def test_sweep_report_has_every_figure(sweep_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WFDMPC_CACHE", str(sweep_dir.parent / "cache"))
    report_dir = sweep_dir.parent / "report"
    result = build_report(sweep_dir, report_dir)
    _check_report(result, report_dir, [f"wfsim-9turb-{f}" for f in SWEEP_FIGURES])
    md = result.markdown.read_text()
    records = json.loads((sweep_dir / "sweep.json").read_text())
    # the table shows each run's RMS tracking error in MW as in the records
    for r in records:
        assert f"{r['rms_tracking_error_W'] * 1e-6:.4g}" in md
    assert "wfdmpc sweep wfsim-9turb --duration 20" in md
    assert result.notes == []


def test_run_and_compare_reports(sweep_dir: Path, tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WFDMPC_CACHE", str(sweep_dir.parent / "cache"))
    run_dir = sweep_dir / "wfsim-9turb" / "w1e3_s0.5"
    result = build_report(run_dir, tmp_path / "run-report")
    _check_report(result, tmp_path / "run-report",
                  ["run-flow", "run-signals", "run-tracking", "run-turbines", "run-del"])
    # a compare directory's layout: compare.json beside centralized/ and distributed/. Both
    # runs here are centralized runs of the sweep (this checks the report's reading only).
    cmp_dir = tmp_path / "compare"
    shutil.copytree(sweep_dir / "wfsim-9turb" / "w1e3_s1", cmp_dir / "centralized")
    shutil.copytree(run_dir, cmp_dir / "distributed")
    cent, dist = (json.loads((cmp_dir / m / "summary.json").read_text())
                  for m in ("centralized", "distributed"))
    (cmp_dir / "compare.json").write_text(json.dumps(compare_table(cent, dist)))
    result = build_report(cmp_dir, tmp_path / "cmp-report", flow=False)
    _check_report(result, tmp_path / "cmp-report",
                  ["compare-signals", "compare-tracking", "compare-turbines", "compare-del"])
    md = result.markdown.read_text()
    rel = 100 * (dist["eF_N"] - cent["eF_N"]) / cent["eF_N"]
    assert (f"| eF (load spread) (kN) | {cent['eF_N'] * 1e-3:.4g} | {dist['eF_N'] * 1e-3:.4g} | "
            f"{rel:+.3f} % |") in md


def test_run_without_scenario_file_has_no_flow_figure(sweep_dir: Path, tmp_path: Path) -> None:
    run_dir = tmp_path / "bare"
    shutil.copytree(sweep_dir / "wfsim-9turb" / "w0_s1", run_dir)
    (run_dir / "scenario.toml").unlink()
    result = build_report(run_dir)
    assert "run-flow.png" not in [p.name for p in result.figures]
    assert any("no scenario.toml" in n for n in result.notes)


def test_paper_table_numbers_follow_from_the_records(sweep_dir: Path, tmp_path: Path) -> None:
    json_path, md_path = write_paper_table(sweep_dir, tmp_path / "results")
    table = json.loads(json_path.read_text())
    records = json.loads((sweep_dir / "sweep.json").read_text())
    assert len(table) == len(records) == 3
    for row in table:
        assert set(row) >= {"u_inf", "w", "s", "mode", "rms_tracking_error_W", "dF_N", "eF_N",
                            "dF_norm", "eF_norm", "del_m4_N"}
    by_s = {r["s"]: r for r in records if r["w"] == 1e3}
    (row,) = load_equalisation_rows(records)  # only s = 0.5 is in this sweep
    expect_eF = 100 * (by_s[0.5]["eF_N"] / by_s[1.0]["eF_N"] - 1)
    expect_dF = 100 * (by_s[0.5]["dF_N"] / by_s[1.0]["dF_N"] - 1)
    assert row["eF_change_pct"] == pytest.approx(expect_eF, rel=1e-12)
    assert row["dF_change_pct"] == pytest.approx(expect_dF, rel=1e-12)
    assert row["paper_eF_change_pct"] is None  # wfsim-9turb is not one of the paper's cases
    md = md_path.read_text()
    assert f"{expect_eF:+.1f} %" in md and f"{expect_dF:+.1f} %" in md
    assert "wfdmpc sweep wfsim-9turb --duration 20" in md
    assert re.search(r"wfdmpc report \S+ --paper-table \S+", md)
    assert "20 controlled steps" in md  # flagged as shorter than the paper's 900 s


def test_paper_numbers_are_matched_to_the_paper_cases() -> None:
    def rec(s: float, eF: float, dF: float) -> dict:
        return {"scenario": "paper-12ms", "mode": "centralized", "u_inf": 12.0, "w": 1e3,
                "s": s, "eF_N": eF, "dF_N": dF}
    rows = load_equalisation_rows([rec(1.0, 100.0, 10.0), rec(0.75, 61.0, 10.2),
                                   rec(0.5, 50.0, 10.5)])
    assert [(r["s"], r["paper_eF_change_pct"], r["paper_dF_change_pct"]) for r in rows] == \
        [(0.75, -39.0, 2.0), (0.5, -50.0, 5.0)]
    assert [round(r["eF_change_pct"], 9) for r in rows] == [-39.0, -50.0]
    assert [round(r["dF_change_pct"], 9) for r in rows] == [2.0, 5.0]


def test_report_cli_refuses_what_it_cannot_read(tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "neither a sweep" in capsys.readouterr().err
    with pytest.raises(ReportError, match="not a directory"):
        build_report(tmp_path / "nope")


def test_committed_scenario_reference_is_up_to_date() -> None:
    from wfdmpc.report.scenario_doc import main as doc_main
    from wfdmpc.report.scenario_doc import scenario_reference

    committed = REPO / "docs" / "scenario-reference.md"
    assert committed.read_text() == scenario_reference(), (
        "regenerate: python -m wfdmpc.report.scenario_doc -o docs/scenario-reference.md")
    assert doc_main(["--check", str(committed)]) == 0
    text = scenario_reference()
    for section in ("[plant.mesh]", "[plant.turbines]", "[control]", "[reference.frequency]",
                    "[run]"):
        assert f"## {section}" in text
    assert "| `w` | float | `1000` | — | ≥ 0 and ≤ 10000 |" in text
