"""Parameter sweeps: the paper's (w, s) grids over scenarios, resumable and run in parallel."""

from wfdmpc.sweep.grid import (
    DEFAULT_SCENARIOS,
    S_SERIES,
    W_FOR_S,
    W_SERIES,
    GridPoint,
    paper_grid,
)
from wfdmpc.sweep.plan import SweepRun, is_finished, plan_sweep, scenario_hash
from wfdmpc.sweep.records import RECORD_KEYS, FinishedRun, sweep_records
from wfdmpc.sweep.runner import SweepError, SweepResult, collect_records, run_sweep

__all__ = [
    "DEFAULT_SCENARIOS", "RECORD_KEYS", "S_SERIES", "W_FOR_S", "W_SERIES", "FinishedRun",
    "GridPoint", "SweepError", "SweepResult", "SweepRun", "collect_records", "is_finished",
    "paper_grid", "plan_sweep", "run_sweep", "scenario_hash", "sweep_records",
]
