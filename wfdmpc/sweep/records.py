"""The records of ``sweep.json``: one per finished run, dF and eF normalised by the w = 0 run.

Pure functions on plain dicts (no files), so the normalisation can be tested on its own.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

# Keys of every record, in this order (the brief's table plus where the run lives).
RECORD_KEYS: tuple[str, ...] = (
    "scenario", "u_inf", "w", "s", "mode", "rms_tracking_error_W", "dF_N", "eF_N", "dF_norm",
    "eF_norm", "del_m4_N", "del_m10_N", "steps", "run_dir", "wall_s")


@dataclass(frozen=True)
class FinishedRun:
    """What a record is made of: the run's place in the sweep and its ``summary.json``."""

    scenario: str
    u_inf_mps: float
    w: float
    s: float
    mode: str
    run_dir: str  # relative to the sweep directory
    summary: dict[str, Any]


def _ratio(value: float | None, base: float | None) -> float | None:
    if value is None or base is None or base == 0:
        return None
    return float(value) / float(base)


def sweep_records(runs: Iterable[FinishedRun]) -> list[dict[str, Any]]:
    """One record per run; ``dF_norm = dF_N / dF_N(w = 0)`` of the same scenario and mode.

    The w = 0 run's own ``dF_norm`` and ``eF_norm`` are exactly 1. Without a w = 0 run in the
    scenario, the normalised values are None (JSON null).
    """
    runs = list(runs)
    base: dict[tuple[str, str], dict[str, Any]] = {}
    for run in runs:
        if run.w == 0:
            base.setdefault((run.scenario, run.mode), run.summary)
    records = []
    for run in runs:
        ref = base.get((run.scenario, run.mode), {})
        sm = run.summary
        records.append({
            "scenario": run.scenario, "u_inf": run.u_inf_mps, "w": run.w, "s": run.s,
            "mode": run.mode,
            "rms_tracking_error_W": sm.get("rms_tracking_error_W"),
            "dF_N": sm.get("dF_N"), "eF_N": sm.get("eF_N"),
            "dF_norm": _ratio(sm.get("dF_N"), ref.get("dF_N")),
            "eF_norm": _ratio(sm.get("eF_N"), ref.get("eF_N")),
            "del_m4_N": sm.get("del_m4_N"), "del_m10_N": sm.get("del_m10_N"),
            "steps": sm.get("steps"), "run_dir": run.run_dir, "wall_s": sm.get("wall_s"),
        })
    return records
