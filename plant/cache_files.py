"""The plant's on-disk caches: where they live, their keys (the solver version), atomic writes.

Light on purpose (numpy only): a role that only reads a cache (the reference's available power,
an agent's filter after the warm-up, a launcher checking that the caches are there) derives
the caches' keys and paths from here without importing the wake solver (numba, scipy: about
0.5 s per process). The spin-up itself is :mod:`plant.spinup`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from wfdmpc.config import PlantConfig

CACHE_ENV = "WFDMPC_CACHE"

# Bump when the discrete model or the solver changes results (the ambient field's synthesis
# included: the spin-up file keeps the field): it invalidates spin-up caches.
SOLVER_VERSION = "wfsim-projection-1"
# What a spin-up file holds besides the farm's snapshot (2: the ambient field and the available
# power, so that no role synthesises the field again or builds a farm to read the power).
SPINUP_FILE_VERSION = "spinup-2"
AMBIENT_FIELD = "ambient_field_mps"  # (n_t, Ny) m/s, when the ambient model is on
AVAILABLE_POWER = "available_power_W"  # the spun-up farm's available power (W, scalar)


def default_cache_dir() -> Path:
    """``$WFDMPC_CACHE`` if set, else ``~/.cache/wfdmpc``."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "wfdmpc"


def cache_key(config: PlantConfig) -> str:
    text = "\n".join((config.model_dump_json(), SOLVER_VERSION, SPINUP_FILE_VERSION))
    if config.site.inflow_source != "constant":  # the file's content, not only its name
        with contextlib.suppress(OSError):
            text += "\n" + hashlib.sha256(Path(config.site.inflow_source).read_bytes()).hexdigest()
    return hashlib.sha256(text.encode()).hexdigest()


def cache_path(config: PlantConfig, cache_dir: Path | None = None) -> Path:
    return (cache_dir or default_cache_dir()) / f"plant-spinup-{cache_key(config)[:32]}.npz"


def read_keyed_npz(path: Path, key: str, names: Sequence[str] | None = None
                   ) -> dict[str, np.ndarray] | None:
    """The arrays of the cache file ``path`` (.npz) if it was written under ``key``: all but
    its ``cache_key``, or only ``names`` (an .npz reads its arrays one by one, when asked).
    None if the file is missing, unreadable, of another key or lacks one of ``names``."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if bytes(data["cache_key"]).decode() != key:
                return None
            wanted = [n for n in data.files if n != "cache_key"] if names is None else names
            return {name: data[name] for name in wanted}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError):
        return None


def spinup_available_power_W(config: PlantConfig, cache_dir: Path | None = None
                             ) -> float | None:
    """The available power (W) the spin-up file of ``config`` holds; None if the file is
    missing, unreadable or of another case (reads two entries, builds no farm)."""
    arrays = read_keyed_npz(cache_path(config, cache_dir), cache_key(config), (AVAILABLE_POWER,))
    return None if arrays is None else float(arrays[AVAILABLE_POWER])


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
