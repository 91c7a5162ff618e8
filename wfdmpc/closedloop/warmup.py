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
:func:`~wfdmpc.closedloop.warmup_cache.restore_estimator` at start-up.

Cached like the spin-up (key, path and reading in :mod:`wfdmpc.closedloop.warmup_cache`, which
the roles import without this module's plant and MPC); files are written atomically; a file
that cannot be read or does not fit is ignored and rebuilt.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from plant import WindFarm, spun_up_farm
from plant.cache_files import save_npz_atomic
from plant.spinup import spun_up_with_available_power
from wfdmpc.closedloop.warmup_cache import (
    OBSERVER_PREFIX,
    PLANT_PREFIX,
    SENSORS_PREFIX,
    read_cache,
    warmup_cache_path,
    warmup_key,
    with_prefix,
)
from wfdmpc.config import Scenario
from wfdmpc.control.sensors import Sensors

if TYPE_CHECKING:
    from wfdmpc.control.observer import Observer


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
        # the Kalman observer is the one with a state (looked up by name: importing its class
        # here would load the filter into every process that only restores a farm, the plant's)
        set_state = getattr(observer, "set_state", None)
        if self.observer_state is not None and set_state is not None:
            set_state(self.observer_state)
        if self.sensors_state is not None:
            sensors.set_state(self.sensors_state)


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
    arrays = read_cache(path, key) if path.exists() else None
    if arrays is not None:
        try:
            farm.restore(with_prefix(arrays, PLANT_PREFIX))
            return StartState(farm, float(arrays["available_power_W"]),
                              with_prefix(arrays, OBSERVER_PREFIX) or None,
                              with_prefix(arrays, SENSORS_PREFIX))
        except (ValueError, KeyError):
            farm = spun_up_farm(scenario.plant, cache_dir)  # a failed restore: start over
    # imported here: the warm-up's controller and filters (cvxpy, filterpy) are needed only to
    # build the cache, never by a process that restores from it (the plant role)
    from wfdmpc.closedloop.warmup_run import warm_up

    start = warm_up(scenario, farm, available_W, on_warmup)
    arrays = {"cache_key": np.frombuffer(key.encode(), dtype=np.uint8),
              "available_power_W": np.array(available_W)}
    arrays.update({PLANT_PREFIX + k: v for k, v in farm.snapshot().items()})
    arrays.update({OBSERVER_PREFIX + k: v for k, v in (start.observer_state or {}).items()})
    arrays.update({SENSORS_PREFIX + k: v for k, v in (start.sensors_state or {}).items()})
    try:
        save_npz_atomic(path, arrays)
    except OSError:  # a read-only cache only costs the warm-up next time
        pass
    return start

