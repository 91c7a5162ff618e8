"""The common warm-up itself (see :mod:`wfdmpc.closedloop.warmup`): the farm QP with w = 0,
s = 1 and the Kalman observer, run on the spun-up farm until ``run.warmup_s``.

Its own module because only the process that builds the warm-up cache needs the controller and
the filters (cvxpy, filterpy, scipy.stats); the roles that restore from the cache do not.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from plant import WindFarm
from wfdmpc.closedloop.warmup import StartState
from wfdmpc.closedloop.warmup_cache import warmup_scenario
from wfdmpc.config import Scenario
from wfdmpc.control.mpc import MpcController
from wfdmpc.control.observer import KalmanObserver, make_observer
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.sensors import Sensors
from wfdmpc.signals import GridReference


def warm_up(scenario: Scenario, farm: WindFarm, available_W: float,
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
