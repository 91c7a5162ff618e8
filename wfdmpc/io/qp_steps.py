"""``qp_steps.jsonl``: the exact data of the farm QP each step of a run solved.

One JSON line per control step, flushed as it is written (a killed run keeps every finished
step): ``step``, ``turbines`` (0-based ids of the QP's rows: every turbine in a centralized run,
the ADMM live set in a distributed one), ``U_mps`` (the rotor-disk speed estimate), ``ct_filtered``
(ĉ(0)), ``ct_prev`` (c(−1)) and ``p_ref_W`` (P_ref(k), k = 1..M, the reference those turbines
shared). With the run's scenario (its QP parameters) this is the whole instance:
``wfdmpc mpc export RUN_DIR --step K`` writes it as ``wfdmpc mpc solve`` reads it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import IO

import numpy as np

FILE_NAME = "qp_steps.jsonl"


def qp_step_record(step: int, turbines: Sequence[int], U_mps: np.ndarray,
                   ct_filtered: np.ndarray, ct_prev: np.ndarray, p_ref_W: np.ndarray) -> dict:
    """One line of the file (floats as Python floats: JSON keeps float64 exactly)."""
    return {"step": int(step), "turbines": [int(i) for i in turbines],
            "U_mps": np.asarray(U_mps, float).tolist(),
            "ct_filtered": np.asarray(ct_filtered, float).tolist(),
            "ct_prev": np.asarray(ct_prev, float).tolist(),
            "p_ref_W": np.asarray(p_ref_W, float).tolist()}


class QPStepLog:
    """Append records to ``DIR/qp_steps.jsonl`` (a fresh file per run)."""

    def __init__(self, run_dir: Path) -> None:
        self.path = Path(run_dir) / FILE_NAME
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] | None = open(self.path, "w")

    def append(self, record: dict) -> None:
        if self._fh is None:
            raise RuntimeError(f"{self.path} is closed")
        self._fh.write(json.dumps(record) + "\n")
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def read_qp_step(run_dir: Path, step: int) -> dict:
    """The record of ``step``; a clear error when the run has none (older run, or no QP)."""
    path = Path(run_dir) / FILE_NAME
    if not path.exists():
        raise FileNotFoundError(f"{run_dir}: no {FILE_NAME} (a proportional run solves no QP; "
                                "runs made before this file existed cannot be exported)")
    steps = []
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            break  # a line cut by a kill
        if rec["step"] == step:
            return rec
        steps.append(rec["step"])
    span = f"{min(steps)}..{max(steps)}" if steps else "none"
    raise KeyError(f"{path}: no QP at step {step} (recorded steps: {span})")
