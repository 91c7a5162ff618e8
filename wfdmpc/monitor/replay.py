"""Replay a finished (or killed) run directory into a :class:`MonitorState`.

Reads what every run leaves: ``scenario.toml`` (the layout), ``timeseries.nc`` (one record per
step: plant outputs at t0 + h against P_ref(t0 + h)), and for distributed runs
``verification.jsonl`` (ADMM iterations, residuals and the gap to the centralized QP per step),
``logs/faults.jsonl`` (injected faults) and ``roles/aggregator.json`` (agents dropped and
rejoined, with their steps). A run killed mid-way replays up to its last recorded step.
"""

from __future__ import annotations

import json
import threading
import time
from collections import defaultdict
from pathlib import Path

import netCDF4
import numpy as np

from wfdmpc.config import Scenario, ScenarioError, load_scenario
from wfdmpc.monitor.state import FarmLayout, MonitorState


def layout_of(scenario: Scenario) -> FarmLayout:
    """Turbine positions, control period and real-time budget (one step of h) of a scenario."""
    t = scenario.plant.turbines
    h = scenario.plant.time.h
    return FarmLayout(x_m=np.asarray(t.x, dtype=float), y_m=np.asarray(t.y, dtype=float),
                      h_s=h, budget_s=h, name=scenario.name)


def run_scenario(run_dir: Path) -> Scenario:
    path = Path(run_dir) / "scenario.toml"
    if not path.exists():
        raise ScenarioError(f"{run_dir}: not a run directory (no scenario.toml; expected the "
                            "output of 'wfdmpc run', 'compare' or 'launch')")
    return load_scenario(path)


def _jsonl(path: Path) -> list[dict]:
    out: list[dict] = []
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a line cut by a kill: everything before it is intact
    return out


class RunFiles:
    """The per-step records of a run directory, indexed by step."""

    def __init__(self, run_dir: Path) -> None:
        run_dir = Path(run_dir)
        self.scenario = run_scenario(run_dir)
        nc_path = run_dir / "timeseries.nc"
        if not nc_path.exists():
            raise ScenarioError(f"{run_dir}: no timeseries.nc (the run has not recorded a step)")
        with netCDF4.Dataset(nc_path) as ds:
            ds.set_auto_mask(False)
            self.time_s = np.asarray(ds["time"][:], dtype=float)
            self.columns = {name: np.asarray(ds[name][:], dtype=float) for name in (
                "power_W", "thrust_N", "ct_applied", "p_ref_W", "solve_s", "plant_step_s")}
        self.verification = {int(r["step"]): r for r in _jsonl(run_dir / "verification.jsonl")}
        self.events: dict[int, list[tuple[str, int, float]]] = defaultdict(list)
        h = self.scenario.plant.time.h
        for f in _jsonl(run_dir / "logs" / "faults.jsonl"):
            # "turbines": the bus indices a fault hit (a host fault: all of them); older logs
            # have only "turbine", the turbine number (WT1 = 1)
            hit = f.get("turbines") or [int(f["turbine"]) - 1]
            kind = str(f["kind"]).removesuffix("-host")
            for index in hit:
                self.events[int(f["step"])].append((kind, int(index), float(f["duration_s"])))
                if kind == "freeze":
                    thaw = round((f["at_s"] + f["duration_s"]) / h)
                    self.events[thaw].append(("thaw", int(index), 0.0))
        agg_path = run_dir / "roles" / "aggregator.json"
        agg = json.loads(agg_path.read_text()) if agg_path.exists() else {}
        self.liveness: dict[int, list[tuple[int, bool]]] = defaultdict(list)
        for d in agg.get("dropped", []):
            self.liveness[int(d["step"])].append((int(d["turbine"]), False))
        for r in agg.get("rejoined", []):
            self.liveness[int(r["step"])].append((int(r["turbine"]), True))

    @property
    def steps(self) -> int:
        return int(self.time_s.size)

    def feed(self, state: MonitorState, step: int) -> None:
        """Put step ``step``'s records into ``state``."""
        for kind, turbine, duration_s in self.events.get(step, []):
            state.on_fault(step, turbine, kind, duration_s)
        for turbine, alive in self.liveness.get(step, []):
            state.on_liveness(turbine, alive)
        c = self.columns
        state.on_record(step, float(self.time_s[step]), c["power_W"][step], c["thrust_N"][step],
                        c["ct_applied"][step], float(c["p_ref_W"][step]),
                        float(c["solve_s"][step] + c["plant_step_s"][step]))
        if (r := self.verification.get(step)) is not None:
            gap = r.get("max_ct_gap") if r.get("verified") else None
            state.on_verification(step, int(r["iterations"]), float(r["primal_residual"]),
                                  float(r["dual_residual"]), gap, float(r["admm_wall_s"]))


def replay(files: RunFiles, state: MonitorState, steps_per_s: float | None = None,
           stop: threading.Event | None = None) -> None:
    """Feed every step of ``files`` into ``state``; ``steps_per_s`` paces it (None: at once)."""
    for step in range(files.steps):
        if stop is not None and stop.is_set():
            return
        files.feed(state, step)
        if steps_per_s:
            time.sleep(1.0 / steps_per_s)
    state.finish()
