"""Spin-up to a developed wake state, cached on disk and reused across runs of the same case.

The cache key is the SHA-256 of the plant configuration (canonical JSON) and
:data:`plant.cache_files.SOLVER_VERSION`, so any change of the case or of the solver's results
gives a new entry. Files are written atomically (temporary file + rename in the same directory,
:func:`plant.cache_files.save_npz_atomic`); a file that cannot be read or does not fit the case
is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from plant.cache_files import cache_key, cache_path, save_npz_atomic
from plant.farm import WindFarm

if TYPE_CHECKING:
    from wfdmpc.config import PlantConfig

def _load(path: Path, farm: WindFarm, key: str) -> bool:
    """Restore ``farm`` from ``path``; False if the file is missing, unreadable or foreign."""
    try:
        with np.load(path, allow_pickle=False) as data:
            snap = {name: data[name] for name in data.files}
        if bytes(snap.pop("cache_key")).decode() != key:
            return False
        if abs(float(snap["time_s"]) - farm.config.time.spinup_s) > 1e-9:
            return False
        farm.restore(snap)
        return True
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError):
        return False


def _save_atomic(path: Path, snap: dict[str, np.ndarray], key: str) -> None:
    save_npz_atomic(path, {"cache_key": np.frombuffer(key.encode(), dtype=np.uint8), **snap})


def spin_up(farm: WindFarm, on_progress: Callable[[int, int], None] | None = None) -> None:
    """Run ``spinup_s`` of simulated time at ``ct_initial`` (turbulence running);
    ``on_progress(done, total)`` (steps) after each step, for a progress display."""
    steps = round(farm.config.time.spinup_s / farm.config.time.h)
    ct = np.full(farm.n_turbines, farm.config.turbines.ct_initial)
    for k in range(steps):
        farm.step_ct(ct)
        if on_progress is not None:
            on_progress(k + 1, steps)


def spun_up_farm(config: PlantConfig, cache_dir: Path | None = None,
                 on_progress: Callable[[int, int], None] | None = None) -> WindFarm:
    """A :class:`WindFarm` (with the C'_T lag) after ``spinup_s``, from the cache if possible.

    The returned farm's clock reads ``spinup_s``; a cache that cannot be written (read-only
    directory) only costs the spin-up next time.
    """
    farm = WindFarm(config, lag=True)
    if config.time.spinup_s == 0:
        return farm
    key = cache_key(config)
    path = cache_path(config, cache_dir)
    if path.exists() and _load(path, farm, key):
        return farm
    farm = WindFarm(config, lag=True)  # a failed restore may have left partial state
    spin_up(farm, on_progress)
    with contextlib.suppress(OSError):
        _save_atomic(path, farm.snapshot(), key)
    return farm


def spun_up_with_available_power(
        config: PlantConfig, cache_dir: Path | None = None,
        on_progress: Callable[[int, int], None] | None = None) -> tuple[WindFarm, float]:
    """The spun-up farm and its available (greedy, rated-capped) farm power in W at that state.

    The one place the available power of a run is obtained: it scales the built-in dispatch
    command, so the closed loop, the plant process and the reference role must agree on it.
    """
    farm = spun_up_farm(config, cache_dir, on_progress)
    return farm, float(np.sum(farm.available_power_W()))
