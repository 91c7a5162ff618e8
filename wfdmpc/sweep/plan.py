"""What a sweep runs: one resolved scenario per (scenario, w, s), each in its own run directory.

A run directory holds ``scenario.toml`` (the resolved scenario, written before the run starts)
and, once the run has started, ``summary.json`` and ``timeseries.nc``. A run is finished when its
``summary.json`` says ``status = "complete"`` and its ``scenario.toml`` hashes to the scenario the
sweep wants now, so a changed scenario or override is re-run and nothing else is.
"""

from __future__ import annotations

import contextlib
import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path

from wfdmpc.config import Scenario, ScenarioError, load_scenario, scenario_to_toml, with_overrides
from wfdmpc.io import run_summary
from wfdmpc.sweep.grid import GridPoint

SCENARIO_FILE = "scenario.toml"
SUMMARY_FILE = "summary.json"
RUN_OUTPUTS = (SUMMARY_FILE, "timeseries.nc", "run.log")


def scenario_hash(scenario: Scenario) -> str:
    """SHA-256 of the scenario's canonical JSON (independent of comments and key order)."""
    return hashlib.sha256(scenario.model_dump_json().encode()).hexdigest()


@dataclass(frozen=True)
class SweepRun:
    """One run of the sweep: ``scenario`` fully resolved (mode, duration, overrides, w, s)."""

    scenario: Scenario
    point: GridPoint
    run_dir: Path
    rel_dir: str  # run_dir relative to the sweep directory, e.g. "paper-9ms/w1e3_s1"

    @property
    def mode(self) -> str:
        return self.scenario.control.mode

    @property
    def steps(self) -> int:
        return self.scenario.controlled_steps


def plan_sweep(bases: list[Scenario], out_dir: Path, grid: list[GridPoint]) -> list[SweepRun]:
    """The runs of ``grid`` for every base scenario, under ``out_dir/<scenario>/<point>``."""
    names = [b.name for b in bases]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ScenarioError(
            f"sweep: scenario names must be distinct (repeated: {', '.join(dupes)})")
    runs = []
    for base in bases:
        for point in grid:
            scenario = with_overrides(base, [f"control.w={point.w!r}", f"control.s={point.s!r}"])
            rel = f"{base.name}/{point.name}"
            runs.append(SweepRun(scenario, point, Path(out_dir) / rel, rel))
    return runs


def read_summary(run_dir: Path) -> dict | None:
    """The run's ``summary.json`` (migrated to the current schema) or None if missing or
    unreadable (e.g. mid-replace)."""
    try:
        return run_summary.read_summary(Path(run_dir) / SUMMARY_FILE).to_json_dict()
    except (OSError, ValueError):
        return None


def is_finished(run: SweepRun) -> bool:
    """True if ``run`` completed earlier with exactly this scenario."""
    summary = read_summary(run.run_dir)
    if not summary or summary.get("status") != "complete":
        return False
    path = run.run_dir / SCENARIO_FILE
    if not path.exists():
        return False
    try:
        load_scenario(path)  # still a valid scenario today
        raw = tomllib.loads(path.read_text())
    except (ScenarioError, tomllib.TOMLDecodeError):
        return False
    # Compare what was written, not what it means today: loading the old file would fill a key
    # added since with today's default and hide that the run used something else.
    return raw == run.scenario.model_dump()


def prepare_run_dir(run: SweepRun) -> Path:
    """Clear a stale attempt's outputs and write the resolved scenario; returns its path."""
    run.run_dir.mkdir(parents=True, exist_ok=True)
    for name in RUN_OUTPUTS:
        with contextlib.suppress(FileNotFoundError):
            (run.run_dir / name).unlink()
    path = run.run_dir / SCENARIO_FILE
    path.write_text(scenario_to_toml(run.scenario))
    return path
