"""The closed loop in one process: plant ↔ sensors ↔ observer ↔ controller at period h.

Order within control step t (t0 = t h after spin-up):
1. read the turbines (noisy), estimate U and ĉ(0); 2. the grid reference gives P_ref(k), k = 1..M;
3. the controller computes the setpoints; 4. the plant advances one step h with them;
5. the step's record (plant outputs at t0 + h against P_ref(t0 + h)) goes to the run recorder
   (:class:`wfdmpc.io.recorder.RunRecorder`: ``timeseries.nc`` and ``summary.json``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wfdmpc.closedloop.flowfile import write_end_flow
from wfdmpc.closedloop.series import RUN_SERIES
from wfdmpc.closedloop.summary import estimate_errors, run_base
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.config import Scenario, scenario_to_toml
from wfdmpc.control.base import FarmController
from wfdmpc.control.mpc import MpcController
from wfdmpc.control.observer import KalmanObserver, Observer, make_observer
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.proportional import ProportionalController
from wfdmpc.control.sensors import Sensors
from wfdmpc.io.progress import StepsBar
from wfdmpc.io.qp_steps import QPStepLog, qp_step_record
from wfdmpc.io.recorder import History, RunRecorder
from wfdmpc.qp.instance import QPParameters
from wfdmpc.signals import GridReference


def make_controller(scenario: Scenario, params: QPParameters, n_turbines: int,
                    mode: str | None = None) -> FarmController:
    """The in-process controller of ``mode`` (default: the scenario's control.mode)."""
    mode = mode or scenario.control.mode
    if mode == "centralized":
        return MpcController(params, n_turbines, "centralized", scenario.control.setpoint)
    if mode == "proportional":
        return ProportionalController(params, n_turbines)
    raise ValueError(f"mode '{mode}' does not run in one process (allowed here: centralized, "
                     "proportional; distributed runs through the launcher)")


def run_closed_loop(scenario: Scenario, out_dir: Path, *, mode: str | None = None,
                    observer: Observer | None = None, progress: bool = True,
                    on_step: Callable[[int], None] | None = None) -> dict:
    """Run spin-up (and the protocol's warm-up) then the controlled window; write
    ``timeseries.nc``, ``summary.json`` and, once complete, ``flow_end.npz``."""
    mode = mode or scenario.control.mode
    wall0 = time.perf_counter()
    params = qp_parameters(scenario)
    # spun up, warmed up: the scenario's common start
    start = starting_state(
        scenario, on_progress=StepsBar(f"{scenario.name} spin-up", progress),
        on_warmup=StepsBar(f"{scenario.name} warm-up", progress))
    farm, available_W = start.farm, start.available_power_W
    n = farm.n_turbines
    h = scenario.plant.time.h
    steps = scenario.controlled_steps
    reference = GridReference.for_scenario(scenario, available_W)
    controller = make_controller(scenario, params, n, mode)
    observer = observer or make_observer(scenario, params)
    sensors = Sensors(scenario.sensors)
    start.restore(observer, sensors)
    base = run_base(scenario, mode, n, available_W)

    def estimator_fields(history: History) -> dict:
        out = estimate_errors(history.array("U_est_mps"), history.array("U_disk_mps"))
        if isinstance(observer, KalmanObserver):  # gate rejections per turbine, this window
            out["estimator_rejections"] = observer.rejections
            out["estimator_rejections_total"] = int(sum(observer.rejections))
        return out

    recorder = RunRecorder(Path(out_dir), RUN_SERIES, n, params, base,
                           scenario_toml=scenario_to_toml(scenario), handle_sigterm=True,
                           wall0_s=wall0, x_m=scenario.plant.turbines.x,
                           y_m=scenario.plant.turbines.y, extra=estimator_fields)
    bar = _progress(steps, f"{scenario.name} {mode}", progress)
    meas = farm.measure()
    ct_prev = np.asarray(meas.ct_command, dtype=float).copy()
    qp_log = QPStepLog(out_dir) if isinstance(controller, MpcController) else None
    try:
        with recorder:
            for t in range(steps):
                t0_s = t * h
                readings = sensors.read(meas.power_W, meas.thrust_N, meas.U_disk_mps,
                                        meas.ct_applied, meas.ct_command)
                obs = observer.observe(t0_s, readings, ct_prev)
                action = controller.compute(obs, reference.horizon(t0_s, params.horizon, h))
                if isinstance(controller, MpcController) and qp_log is not None \
                        and (d := controller.last_data) is not None:
                    qp_log.append(qp_step_record(t, range(n), d.U_mps, d.ct_filtered,
                                                 d.ct_prev, d.p_ref_W))
                tp = time.perf_counter()
                meas = farm.step_power(action.power_setpoint_W)
                plant_s = time.perf_counter() - tp
                ct_prev = np.asarray(action.ct_command, dtype=float)
                ref = reference.at(t0_s + h)
                recorder.record(t0_s + h, {
                    "power_W": meas.power_W, "thrust_N": meas.thrust_N,
                    "ct_applied": meas.ct_applied, "ct_command": action.ct_command,
                    "power_setpoint_W": action.power_setpoint_W, "U_disk_mps": meas.U_disk_mps,
                    "U_est_mps": obs.U_mps, "farm_power_W": float(np.sum(meas.power_W)),
                    "p_ref_W": ref.p_ref_W, "p_cmd_W": ref.p_cmd_W, "f_Hz": ref.f_meas_Hz,
                    "u_inflow_mps": meas.u_inflow_mps, "solve_s": action.solve_s,
                    "plant_step_s": plant_s,
                })
                bar.update(1)
                if on_step is not None:
                    on_step(t)
            write_end_flow(farm, Path(out_dir))  # the report's flow figure: the final field
    finally:
        bar.close()
        if qp_log is not None:
            qp_log.close()
    return recorder.summary.to_json_dict()


def _progress(total: int, desc: str, enabled: bool):
    return tqdm(total=total, desc=desc, unit="step", disable=not enabled, dynamic_ncols=True)
