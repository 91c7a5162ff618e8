"""The flow field at the end of a run (``flow_end.npz`` in the run directory), for the figures.

Written once, atomically, when a run completes: u and v (m/s) on their staggered grids, the
plant clock (s) and the applied C'_T; the report's flow figure prefers it to the spun-up field.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from plant import WindFarm
from plant.spinup import save_npz_atomic

FLOW_END_FILE = "flow_end.npz"


def write_end_flow(farm: WindFarm, run_dir: Path) -> Path:
    """Save ``farm``'s flow now into ``run_dir/flow_end.npz``; its path."""
    path = Path(run_dir) / FLOW_END_FILE
    save_npz_atomic(path, {"u_mps": farm.u_mps, "v_mps": farm.v_mps, "x_u_m": farm.x_u,
                           "y_u_m": farm.y_u, "time_s": np.array(farm.time_s),
                           "ct_applied": farm.ct_applied.copy()})
    return path


def read_end_flow(run_dir: Path) -> dict[str, np.ndarray] | None:
    """The arrays of ``run_dir/flow_end.npz``, or None if it is missing or unreadable."""
    path = Path(run_dir) / FLOW_END_FILE
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None
