"""The warm-up cache (:mod:`wfdmpc.closedloop.warmup`) as its readers see it: key, path, arrays.

The roles of a distributed run only read what the launcher's warm-up left on disk: the
reference its available power, each agent its own Kalman filter. This module gives them the
cache's key, path and arrays without importing the warm-up itself (the plant's solver, the
centralized MPC, cvxpy: about 1 s per process on the 2-core machine); only a role started
without a cache (no launcher built it) imports the builder, to build it.

The key is the SHA-256 of the warm-up scenario's canonical JSON (the scenario with w = 0, s = 1,
centralized, default distributed settings, no name) with the plant solver's and the warm-up's
versions. A file holds ``cache_key``, ``available_power_W`` and the plant's, the observer's and
the sensors' arrays under the prefixes below.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from plant.cache_files import (
    SOLVER_VERSION,
    cache_key,
    cache_path,
    default_cache_dir,
    read_keyed_npz,
    spinup_available_power_W,
)
from wfdmpc.config import DistributedConfig, Scenario, scenario_from_dict

if TYPE_CHECKING:
    from wfdmpc.estimator import TurbineEstimator

# Bump when the warm-up's controller or what it snapshots changes: it invalidates the caches.
WARMUP_VERSION = "warmup-3"  # 3: the filter in log state (ln U, ln ĉ, ln ρ)
PLANT_PREFIX, OBSERVER_PREFIX, SENSORS_PREFIX = "plant.", "observer.", "sensors."

# a scenario's JSON -> its warm-up key, per process: deriving the key validates a whole
# scenario (8 ms at 64 turbines, its spacing check O(N²)), and every agent of a host asks for
# the same one at its first step
_KEYS: dict[str, str] = {}
# (warm-up cache file, its modification time) -> its filters' arrays
_OBSERVER_STATES: dict[tuple[Path, int], dict[str, np.ndarray]] = {}
_MEMO_MAX = 16


def warmup_scenario(scenario: Scenario) -> Scenario:
    """The scenario the common warm-up runs: w = 0, s = 1, centralized, nothing run-specific."""
    data = scenario.model_dump()
    data["name"], data["description"] = "warmup", ""
    data["control"].update(w=0.0, s=1.0, mode="centralized")
    data["distributed"] = DistributedConfig().model_dump()
    return scenario_from_dict(data, "warm-up scenario")


def warmup_key(scenario: Scenario) -> str:
    given = scenario.model_dump_json()
    if (key := _KEYS.get(given)) is None:
        text = "\n".join((warmup_scenario(scenario).model_dump_json(), SOLVER_VERSION,
                          WARMUP_VERSION))
        key = hashlib.sha256(text.encode()).hexdigest()
        if len(_KEYS) >= _MEMO_MAX:
            _KEYS.clear()
        _KEYS[given] = key
    return key


def warmup_cache_path(scenario: Scenario, cache_dir: Path | None = None) -> Path:
    return (cache_dir or default_cache_dir()) / f"warmup-{warmup_key(scenario)[:32]}.npz"


def with_prefix(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The arrays stored under ``prefix``, the prefix removed from their names."""
    return {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}


def read_cache(path: Path, key: str) -> dict[str, np.ndarray] | None:
    """The cached arrays, or None if the file is missing, unreadable or of another scenario."""
    return read_keyed_npz(path, key)


def has_key(path: Path, key: str) -> bool:
    """True if the cache file ``path`` (.npz) is readable and was written under ``key``; reads
    only its ``cache_key`` entry."""
    return read_keyed_npz(path, key, ()) is not None


def caches_ready(scenario: Scenario, cache_dir: Path | None = None) -> bool:
    """True if :func:`~wfdmpc.closedloop.warmup.starting_state` would only read caches: the
    spin-up file and (with a warm-up) the warm-up file hold this scenario's keys. A launcher
    asks before it fills them: building the farm only to find them there costs it the plant's
    imports and half a second (the ambient field's synthesis) before it can start the roles."""
    files = [(cache_path(scenario.plant, cache_dir), cache_key(scenario.plant))]
    if scenario.run.warmup_s > 0:
        files.append((warmup_cache_path(scenario, cache_dir), warmup_key(scenario)))
    return all(has_key(path, key) for path, key in files)


def _build(scenario: Scenario, cache_dir: Path | None) -> float:
    """Run the spin-up and warm-up here (caching them); the available power (W).

    Imported here, not at the top: the builder pulls the plant's solver and the centralized MPC,
    which a role reading the launcher's cache never needs (start-up time, see the module doc).
    """
    from wfdmpc.closedloop.warmup import starting_state

    return starting_state(scenario, cache_dir).available_power_W


def _cached_arrays(scenario: Scenario, cache_dir: Path | None) -> dict[str, np.ndarray]:
    """The warm-up cache's arrays (built first if missing), without building a farm from them:
    what a role that needs only a part of the starting state reads."""
    path = warmup_cache_path(scenario, cache_dir)
    arrays = read_cache(path, warmup_key(scenario)) if path.exists() else None
    if arrays is None:
        _build(scenario, cache_dir)  # builds and caches it (the launcher normally has)
        arrays = read_cache(path, warmup_key(scenario))
    if arrays is None:
        raise OSError(f"the warm-up cache {path} cannot be written or read")
    return arrays


def start_available_power_W(scenario: Scenario, cache_dir: Path | None = None) -> float:
    """The available power the scenario's reference is built from (W), as
    :func:`~wfdmpc.closedloop.warmup.starting_state` gives it, but read from the warm-up cache
    without restoring a farm (the reference role). Without a warm-up it is the spun-up farm's,
    read from the spin-up file (built first if missing)."""
    if scenario.run.warmup_s == 0:
        power_W = spinup_available_power_W(scenario.plant, cache_dir)
        return _build(scenario, cache_dir) if power_W is None else power_W
    return float(_cached_arrays(scenario, cache_dir)["available_power_W"])


def restore_estimator(scenario: Scenario, turbine: int, estimator: TurbineEstimator,
                      cache_dir: Path | None = None) -> bool:
    """A distributed agent's start-up: put turbine ``turbine``'s filter where the warm-up left
    it. False (filter untouched) when the scenario has no warm-up; the launcher builds the cache
    before it starts the roles, so an agent only reads its own filter's arrays."""
    if scenario.run.warmup_s == 0:
        return False
    path = warmup_cache_path(scenario, cache_dir)
    seen = (path, path.stat().st_mtime_ns) if path.exists() else None
    state = _OBSERVER_STATES.get(seen) if seen is not None else None
    if state is None:  # read once per process and file, not once per agent of a host
        state = with_prefix(_cached_arrays(scenario, cache_dir), OBSERVER_PREFIX)
        if len(_OBSERVER_STATES) >= _MEMO_MAX:
            _OBSERVER_STATES.clear()
        _OBSERVER_STATES[(path, path.stat().st_mtime_ns)] = state
    if not state:
        return False
    estimator.set_state({k: v[turbine] for k, v in state.items()})
    return True
