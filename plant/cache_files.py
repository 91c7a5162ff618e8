"""The plant's on-disk caches: where they live, the solver version that keys them, atomic writes.

Light on purpose (numpy only): a role that only reads a cache (the reference's available power,
an agent's filter after the warm-up) derives the cache's key and path from here without
importing the wake solver (numba, scipy: about 0.5 s per process).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

CACHE_ENV = "WFDMPC_CACHE"

# Bump when the discrete model or the solver changes results: it invalidates spin-up caches.
SOLVER_VERSION = "wfsim-projection-1"


def default_cache_dir() -> Path:
    """``$WFDMPC_CACHE`` if set, else ``~/.cache/wfdmpc``."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "wfdmpc"


def save_npz_atomic(path: Path, arrays: dict[str, Any]) -> None:
    # Any: numpy's stub matches unpacked **arrays against savez's allow_pickle flag
    """Write ``arrays`` to ``path`` (.npz) atomically: temporary file, fsync, rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
