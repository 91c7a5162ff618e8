"""The closed loop in one process: plant ↔ sensors ↔ observer ↔ controller at period h.

Order within control step t (t0 = t h after spin-up):
1. read the turbines (noisy), estimate U and ĉ(0); 2. the grid reference gives P_ref(k), k = 1..M;
3. the controller computes the setpoints; 4. the plant advances one step h with them;
5. the step's record (plant outputs at t0 + h against P_ref(t0 + h)) is appended to disk.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wfdmpc.closedloop.flowfile import write_end_flow
from wfdmpc.closedloop.series import RUN_SERIES
from wfdmpc.closedloop.summary import run_summary
from wfdmpc.config import Scenario, scenario_to_toml
from wfdmpc.control.base import FarmController
from wfdmpc.control.mpc import MpcController
from wfdmpc.control.observer import KalmanObserver, Observer, make_observer
from wfdmpc.control.params import qp_parameters
from wfdmpc.control.proportional import ProportionalController
from wfdmpc.control.sensors import Sensors
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.io.timeseries import TimeSeriesWriter
from wfdmpc.qp.instance import QPParameters

SUMMARY_EVERY_STEPS = 25  # how often the partial summary is refreshed during a run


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


@dataclass
class History:
    """In-memory copy of what was recorded, for the summary (shapes (T, N) or (T,))."""

    series: dict[str, list] = field(default_factory=lambda: {s.name: [] for s in RUN_SERIES})

    def add(self, record: dict[str, np.ndarray | float]) -> None:
        for name, value in record.items():
            self.series[name].append(np.array(value, dtype=float, copy=True))

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.series[name])

    @property
    def steps(self) -> int:
        return len(self.series["farm_power_W"])


def run_closed_loop(scenario: Scenario, out_dir: Path, *, mode: str | None = None,
                    observer: Observer | None = None, progress: bool = True,
                    on_step: Callable[[int], None] | None = None) -> dict:
    """Run spin-up (and the protocol's warm-up) then the controlled window; write
    ``timeseries.nc`` and ``summary.json``."""
    from wfdmpc.closedloop.warmup import starting_state
    from wfdmpc.signals import GridReference

    mode = mode or scenario.control.mode
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.toml").write_text(scenario_to_toml(scenario))  # what ran, exactly
    wall0 = time.perf_counter()
    params = qp_parameters(scenario)
    start = starting_state(scenario)  # spun up, warmed up: the scenario's common start
    farm, available_W = start.farm, start.available_power_W
    n = farm.n_turbines
    h = scenario.plant.time.h
    steps = scenario.controlled_steps
    reference = GridReference.for_scenario(scenario, available_W)
    controller = make_controller(scenario, params, n, mode)
    observer = observer or make_observer(scenario, params)
    sensors = Sensors(scenario.sensors)
    start.restore(observer, sensors)

    meta = {"scenario": scenario.name, "mode": mode, "turbines": n, "steps_planned": steps,
            "h_s": h, "w": scenario.control.w, "s": scenario.control.s,
            "u_inf_ms": scenario.plant.site.u_inf, "available_power_W": available_W,
            "warmup_s": scenario.run.warmup_s}
    history = History()
    status = "incomplete"  # until the last step: what a killed run leaves on disk
    write_json_atomic(out_dir / "summary.json", {**meta, "status": status, "steps": 0})
    writer = TimeSeriesWriter(out_dir / "timeseries.nc", RUN_SERIES, n,
                              attrs={k: v for k, v in meta.items() if not isinstance(v, bool)})
    bar = _progress(steps, f"{scenario.name} {mode}", progress)
    meas = farm.measure()
    ct_prev = np.asarray(meas.ct_command, dtype=float).copy()
    try:
        for t in range(steps):
            t0_s = t * h
            readings = sensors.read(meas.power_W, meas.thrust_N, meas.U_disk_ms, meas.ct_applied,
                                    meas.ct_command)
            obs = observer.observe(t0_s, readings, ct_prev)
            action = controller.compute(obs, reference.horizon(t0_s, params.horizon, h))
            tp = time.perf_counter()
            meas = farm.step_power(action.power_setpoint_W)
            plant_s = time.perf_counter() - tp
            ct_prev = np.asarray(action.ct_command, dtype=float)
            ref = reference.at(t0_s + h)
            record = {
                "power_W": meas.power_W, "thrust_N": meas.thrust_N,
                "ct_applied": meas.ct_applied, "ct_command": action.ct_command,
                "power_setpoint_W": action.power_setpoint_W, "U_disk_ms": meas.U_disk_ms,
                "U_est_ms": obs.U_ms, "farm_power_W": float(np.sum(meas.power_W)),
                "p_ref_W": ref.p_ref_W, "p_cmd_W": ref.p_cmd_W, "f_Hz": ref.f_meas_Hz,
                "u_inflow_ms": meas.u_inflow_ms, "solve_s": action.solve_s,
                "plant_step_s": plant_s,
            }
            writer.append(t0_s + h, record)
            history.add(record)
            bar.update(1)
            if on_step is not None:
                on_step(t)
            if (t + 1) % SUMMARY_EVERY_STEPS == 0 and t + 1 < steps:
                write_json_atomic(out_dir / "summary.json", _with_rejections(run_summary(
                    meta, history, params, time.perf_counter() - wall0, "incomplete"), observer))
        status = "complete"
        write_end_flow(farm, out_dir)  # the report's flow figure: the field the run ended in
    except BaseException:
        status = "failed"
        raise
    finally:
        bar.close()
        writer.close()
        summary = _with_rejections(
            run_summary(meta, history, params, time.perf_counter() - wall0, status), observer)
        write_json_atomic(out_dir / "summary.json", summary)
    return summary


def _with_rejections(summary: dict, observer: Observer) -> dict:
    """Add the Kalman filters' gate rejections per turbine (measured window) to ``summary``."""
    if isinstance(observer, KalmanObserver):
        summary["estimator_rejections"] = observer.rejections
        summary["estimator_rejections_total"] = int(sum(observer.rejections))
    return summary


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", disable=not enabled, dynamic_ncols=True)
