"""The paper's protocol: every run of a scenario starts from one common settled, controlled state.

Zhong et al. measure "900 s after the WF operation stabilization". Here: the spin-up
(:mod:`plant.spinup`, wakes developed at ``ct_initial``), then ``run.warmup_s`` under one common
controller — the farm QP with w = 0, s = 1, the scenario's other settings — tracking the
scenario's reference from its signal time 0 (:meth:`GridReference.for_scenario`, phase
"warmup"). What it ends in is snapshotted: the plant (flow, applied and commanded C'_T,
turbulence state and clock), every turbine's Kalman filter, the sensor-noise stream, and the
available power the reference is built from. Every (w, s) run of the scenario, centralized or
distributed, starts its measured window from that snapshot, and the reference continues from
signal time ``warmup_s``; a distributed agent restores its own filter with
:func:`restore_estimator` at start-up.

Cached like the spin-up: the key is the SHA-256 of the warm-up scenario's canonical JSON (the
scenario with w = 0, s = 1, centralized, default distributed settings, no name) with the plant
solver's and this module's versions; files are written atomically; a file that cannot be read
or does not fit is ignored and rebuilt.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant import SOLVER_VERSION, WindFarm, default_cache_dir, spun_up_farm
from plant.spinup import save_npz_atomic, spun_up_with_available_power
from wfdmpc.config import DistributedConfig, Scenario, scenario_from_dict
from wfdmpc.control.mpc import MpcController
from wfdmpc.control.observer import KalmanObserver, Observer, make_observer
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.sensors import Sensors
from wfdmpc.estimator import TurbineEstimator
from wfdmpc.signals import GridReference

# Bump when the warm-up's controller or what it snapshots changes: it invalidates the caches.
WARMUP_VERSION = "warmup-3"  # 3: the filter in log state (ln U, ln ĉ, ln ρ)
_PLANT, _OBSERVER, _SENSORS = "plant.", "observer.", "sensors."


def warmup_scenario(scenario: Scenario) -> Scenario:
    """The scenario the common warm-up runs: w = 0, s = 1, centralized, nothing run-specific."""
    data = scenario.model_dump()
    data["name"], data["description"] = "warmup", ""
    data["control"].update(w=0.0, s=1.0, mode="centralized")
    data["distributed"] = DistributedConfig().model_dump()
    return scenario_from_dict(data, "warm-up scenario")


# a scenario's JSON -> its warm-up key, per process: deriving the key validates a whole
# scenario (8 ms at 64 turbines, its spacing check O(N²)), and every agent of a host asks for
# the same one at its first step
_KEYS: dict[str, str] = {}
# (warm-up cache file, its modification time) -> its filters' arrays
_OBSERVER_STATES: dict[tuple[Path, int], dict[str, np.ndarray]] = {}
_MEMO_MAX = 16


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


@dataclass
class StartState:
    """Where a run's measured window starts: the farm, the available power of its reference and
    (after a warm-up) the filters' and the sensors' states to continue from."""

    farm: WindFarm
    available_power_W: float
    observer_state: dict[str, np.ndarray] | None = None
    sensors_state: dict[str, np.ndarray] | None = None

    def restore(self, observer: Observer, sensors: Sensors) -> None:
        """Continue ``observer`` (a Kalman observer; others keep no state) and ``sensors``."""
        if self.observer_state is not None and isinstance(observer, KalmanObserver):
            observer.set_state(self.observer_state)
        if self.sensors_state is not None:
            sensors.set_state(self.sensors_state)


def _prefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    return {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}


def _read(path: Path, key: str) -> dict[str, np.ndarray] | None:
    """The cached arrays, or None if the file is missing, unreadable or of another scenario."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        if bytes(arrays.pop("cache_key")).decode() != key:
            return None
        return arrays
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError):
        return None


def _warm_up(scenario: Scenario, farm: WindFarm, available_W: float,
             on_progress: Callable[[int, int], None] | None = None) -> StartState:
    """Run the common warm-up on ``farm`` (in place) and return the state it ends in;
    ``on_progress(done, total)`` after every step."""
    ws = warmup_scenario(scenario)
    params = qp_parameters(ws)
    h, M = ws.plant.time.h, params.horizon
    reference = GridReference.for_scenario(ws, available_W, phase="warmup")
    controller = MpcController(params, farm.n_turbines, "centralized", ws.control.setpoint)
    observer = make_observer(ws, params)
    sensors = Sensors(ws.sensors)
    meas = farm.measure()
    ct_prev = np.asarray(meas.ct_command, dtype=float).copy()
    steps = round(ws.run.warmup_s / h)
    for t in range(steps):
        if on_progress is not None:
            on_progress(t + 1, steps)
        readings = sensors.read(meas.power_W, meas.thrust_N, meas.U_disk_mps, meas.ct_applied,
                                meas.ct_command)
        obs = observer.observe(t * h, readings, ct_prev)
        action = controller.compute(obs, reference.horizon(t * h, M, h))
        meas = farm.step_power(action.power_setpoint_W)
        ct_prev = np.asarray(action.ct_command, dtype=float)
    obs_state = observer.state() if isinstance(observer, KalmanObserver) else None
    return StartState(farm, available_W, obs_state, sensors.state())


def starting_state(scenario: Scenario, cache_dir: Path | None = None,
                   on_progress: Callable[[int, int], None] | None = None,
                   on_warmup: Callable[[int, int], None] | None = None) -> StartState:
    """The state the scenario's measured window starts from (see module doc).

    Without a warm-up (``run.warmup_s = 0``): the spun-up farm and its greedy available power.
    """
    # greedy available power: the spun-up farm's; on_progress(done, total) reports the spin-up
    farm, available_W = spun_up_with_available_power(scenario.plant, cache_dir, on_progress)
    if scenario.run.warmup_s == 0:
        return StartState(farm, available_W)
    key = warmup_key(scenario)
    path = warmup_cache_path(scenario, cache_dir)
    arrays = _read(path, key) if path.exists() else None
    if arrays is not None:
        try:
            farm.restore(_prefixed(arrays, _PLANT))
            return StartState(farm, float(arrays["available_power_W"]),
                              _prefixed(arrays, _OBSERVER) or None, _prefixed(arrays, _SENSORS))
        except (ValueError, KeyError):
            farm = spun_up_farm(scenario.plant, cache_dir)  # a failed restore: start over
    start = _warm_up(scenario, farm, available_W, on_warmup)
    arrays = {"cache_key": np.frombuffer(key.encode(), dtype=np.uint8),
              "available_power_W": np.array(available_W)}
    arrays.update({_PLANT + k: v for k, v in farm.snapshot().items()})
    arrays.update({_OBSERVER + k: v for k, v in (start.observer_state or {}).items()})
    arrays.update({_SENSORS + k: v for k, v in (start.sensors_state or {}).items()})
    try:
        save_npz_atomic(path, arrays)
    except OSError:  # a read-only cache only costs the warm-up next time
        pass
    return start


def _cached_arrays(scenario: Scenario, cache_dir: Path | None) -> dict[str, np.ndarray]:
    """The warm-up cache's arrays (built first if missing), without building a farm from them:
    what a role that needs only a part of the starting state reads."""
    path = warmup_cache_path(scenario, cache_dir)
    arrays = _read(path, warmup_key(scenario)) if path.exists() else None
    if arrays is None:
        starting_state(scenario, cache_dir)  # builds and caches it (the launcher normally has)
        arrays = _read(path, warmup_key(scenario))
    if arrays is None:
        raise OSError(f"the warm-up cache {path} cannot be written or read")
    return arrays


def start_available_power_W(scenario: Scenario, cache_dir: Path | None = None) -> float:
    """The available power the scenario's reference is built from (W), as :func:`starting_state`
    gives it, but read from the warm-up cache without restoring a farm (the reference role)."""
    if scenario.run.warmup_s == 0:
        return starting_state(scenario, cache_dir).available_power_W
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
        state = _prefixed(_cached_arrays(scenario, cache_dir), _OBSERVER)
        if len(_OBSERVER_STATES) >= _MEMO_MAX:
            _OBSERVER_STATES.clear()
        _OBSERVER_STATES[(path, path.stat().st_mtime_ns)] = state
    if not state:
        return False
    estimator.set_state({k: v[turbine] for k, v in state.items()})
    return True
