"""Spin-up to a developed wake state, cached on disk and reused across runs of the same case.

The cache key is the SHA-256 of the plant configuration (canonical JSON),
:data:`plant.cache_files.SOLVER_VERSION` and the file's layout version, so any change of the case
or of the solver's results gives a new entry. Besides the farm's snapshot a file holds the
spun-up farm's available power and, with the ambient turbulence model, the ambient field the farm
ran with: restoring it synthesises nothing (minutes of Cholesky factors at 1024 turbines, and
the plant and the reference did it at once on every start-up). Files are written atomically
(temporary file + rename in the same directory, :func:`plant.cache_files.save_npz_atomic`); a
file that cannot be read or does not fit the case is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from plant.cache_files import (
    AMBIENT_FIELD,
    AVAILABLE_POWER,
    cache_key,
    cache_path,
    read_keyed_npz,
    save_npz_atomic,
)
from plant.farm import WindFarm

if TYPE_CHECKING:
    from wfdmpc.config import PlantConfig


def _read(path: Path, config: PlantConfig, key: str) -> dict[str, np.ndarray] | None:
    """The spin-up file's arrays; None if it is missing, unreadable, foreign or of another
    spin-up time."""
    snap = read_keyed_npz(path, key)
    if snap is None or "time_s" not in snap \
            or abs(float(snap["time_s"]) - config.time.spinup_s) > 1e-9:
        return None
    return snap


def _save_atomic(path: Path, snap: dict[str, np.ndarray], key: str) -> None:
    save_npz_atomic(path, {"cache_key": np.frombuffer(key.encode(), dtype=np.uint8), **snap})


def _spinup_file(farm: WindFarm) -> dict[str, np.ndarray]:
    """What a spin-up file holds: the farm's snapshot, its available power and (ambient model)
    the ambient field it ran with."""
    arrays = {**farm.snapshot(), AVAILABLE_POWER: np.array(np.sum(farm.available_power_W()))}
    if farm.ambient is not None:
        arrays[AMBIENT_FIELD] = farm.ambient.field_mps
    return arrays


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
    return spun_up_with_available_power(config, cache_dir, on_progress)[0]


def spun_up_with_available_power(
        config: PlantConfig, cache_dir: Path | None = None,
        on_progress: Callable[[int, int], None] | None = None) -> tuple[WindFarm, float]:
    """The spun-up farm and its available (greedy, rated-capped) farm power in W at that state.

    The one place the available power of a run is obtained: it scales the built-in dispatch
    command, so the closed loop, the plant process and the reference role must agree on it.
    It is computed once, on the farm that spun up, and kept in the spin-up file
    (:func:`plant.cache_files.spinup_available_power_W` reads it without building a farm).
    """
    if config.time.spinup_s == 0:
        farm = WindFarm(config, lag=True)
        return farm, float(np.sum(farm.available_power_W()))
    key = cache_key(config)
    path = cache_path(config, cache_dir)
    snap = _read(path, config, key) if path.exists() else None
    if snap is not None:
        try:
            farm = WindFarm(config, lag=True, ambient_field_mps=snap.get(AMBIENT_FIELD))
            farm.restore(snap)
            return farm, float(snap[AVAILABLE_POWER])
        except (ValueError, KeyError):
            pass  # a file that does not fit the case: spin up again
    farm = WindFarm(config, lag=True)
    spin_up(farm, on_progress)
    arrays = _spinup_file(farm)
    with contextlib.suppress(OSError):
        _save_atomic(path, arrays, key)
    return farm, float(arrays[AVAILABLE_POWER])
