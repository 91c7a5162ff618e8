"""Read what runs, compares and sweeps wrote: summaries, time series and resolved scenarios.

Three kinds of directory are understood:

- a run directory: ``summary.json`` and ``timeseries.nc`` (and ``scenario.toml`` if the sweep or
  the run wrote one);
- a compare directory: ``compare.json`` and the run directories ``centralized/``, ``distributed/``;
- a sweep directory: ``sweep.json`` (records, each naming its run directory) and the runs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wfdmpc.config import Scenario, ScenarioError, load_scenario
from wfdmpc.io.run_summary import read_summary
from wfdmpc.io.timeseries import read_timeseries

COMPARE_FILE = "compare.json"
COMPARE_MODES = ("centralized", "distributed")


class ReportError(ValueError):
    """The directory holds nothing a report can be made of; the message says what is missing."""


@dataclass
class RunData:
    """One run: its summary, its recorded series (``time`` in s, shape (T,)), its scenario.

    Per-turbine series have shape (T, N); ``scenario`` is None when the run directory has no
    ``scenario.toml`` (then no flow-field figure can be made for it).
    """

    run_dir: Path
    label: str
    summary: dict[str, Any]
    series: dict[str, np.ndarray]
    scenario: Scenario | None = None
    record: dict[str, Any] = field(default_factory=dict)  # the sweep record, if any

    @property
    def w(self) -> float:
        return float(self.record.get("w", self.summary.get("w", float("nan"))))

    @property
    def s(self) -> float:
        return float(self.record.get("s", self.summary.get("s", float("nan"))))

    @property
    def n_turbines(self) -> int:
        return int(self.summary.get("turbines") or self.series["power_W"].shape[1])

    @property
    def time_s(self) -> np.ndarray:
        return self.series["time"]


def load_run(run_dir: Path, label: str | None = None, record: dict | None = None) -> RunData:
    """A run directory as :class:`RunData`; refuses one without a summary or time series."""
    run_dir = Path(run_dir)
    summary_path, series_path = run_dir / "summary.json", run_dir / "timeseries.nc"
    for path in (summary_path, series_path):
        if not path.exists():
            raise ReportError(f"{run_dir}: no {path.name} (not a run directory, or the run has "
                              "not started)")
    try:
        summary = read_summary(summary_path).to_json_dict()
    except ValueError as err:
        raise ReportError(str(err)) from None
    scenario = None
    if (run_dir / "scenario.toml").exists():
        try:
            scenario = load_scenario(run_dir / "scenario.toml")
        except ScenarioError:
            scenario = None
    series = read_timeseries(series_path)
    if series["time"].size < 2:
        raise ReportError(f"{run_dir}: the time series has {series['time'].size} step(s); a "
                          "report needs at least 2")
    return RunData(run_dir, label or run_dir.name, summary, series, scenario, dict(record or {}))


@dataclass
class SweepData:
    """A sweep: its records and the runs they name, grouped by scenario (in file order)."""

    sweep_dir: Path
    records: list[dict[str, Any]]
    runs: dict[str, list[RunData]]  # scenario name -> runs
    meta: dict[str, Any]


def load_sweep(sweep_dir: Path) -> SweepData:
    sweep_dir = Path(sweep_dir)
    records = json.loads((sweep_dir / "sweep.json").read_text())
    if not isinstance(records, list) or not records:
        raise ReportError(f"{sweep_dir}/sweep.json holds no records (no run of the sweep has "
                          "completed)")
    runs: dict[str, list[RunData]] = {}
    for rec in records:
        for key in ("scenario", "w", "s", "run_dir"):
            if key not in rec:
                raise ReportError(f"{sweep_dir}/sweep.json: a record has no '{key}'")
        run = load_run(sweep_dir / rec["run_dir"], record=rec)
        runs.setdefault(rec["scenario"], []).append(run)
    meta_path = sweep_dir / "sweep-meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    return SweepData(sweep_dir, records, runs, meta)


@dataclass
class CompareData:
    """A compare directory: ``compare.json`` as written, and its two runs."""

    compare_dir: Path
    compare: dict[str, Any]
    runs: list[RunData]


def load_compare(compare_dir: Path) -> CompareData:
    compare_dir = Path(compare_dir)
    compare = json.loads((compare_dir / COMPARE_FILE).read_text())
    runs = [load_run(compare_dir / mode, label=mode) for mode in COMPARE_MODES
            if (compare_dir / mode / "summary.json").exists()]
    if not runs:
        raise ReportError(f"{compare_dir}: compare.json but neither of the run directories "
                          f"{', '.join(m + '/' for m in COMPARE_MODES)}")
    return CompareData(compare_dir, compare if isinstance(compare, dict) else {}, runs)


def directory_kind(path: Path) -> str:
    """``sweep``, ``compare`` or ``run``; ReportError if ``path`` is none of them."""
    path = Path(path)
    if not path.is_dir():
        raise ReportError(f"{path}: not a directory")
    if (path / "sweep.json").exists():
        return "sweep"
    if (path / COMPARE_FILE).exists():
        return "compare"
    if (path / "summary.json").exists():
        return "run"
    raise ReportError(f"{path}: neither a sweep (sweep.json), a compare (compare.json) nor a run "
                      "directory (summary.json)")
