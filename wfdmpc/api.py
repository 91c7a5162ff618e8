"""The Python API: run, load and compare closed-loop runs, and solve one farm QP.

What ``wfdmpc run``/``compare``/``mpc solve`` do, for notebooks and scripts (see docs/api.md)::

    import wfdmpc
    r = wfdmpc.run("wfsim-9turb", duration_s=60, set={"w": 1e3})
    r.summary["rms_tracking_error_W"], r.timeseries["farm_power_W"]

Every run writes a run directory, as the command line does; without ``out`` it is a temporary
directory that lives as long as the :class:`RunResult` (``.keep(path)`` copies it somewhere).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wfdmpc.closedloop import run_closed_loop
from wfdmpc.config import Scenario, ScenarioError, load_scenario
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch import MonitorPlan, run_distributed
from wfdmpc.launch.faults import Fault, parse_fault
from wfdmpc.metrics.compare_table import compare_markdown, compare_table
from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData
from wfdmpc.qp.instance_json import instance_from_dict, load_instance
from wfdmpc.qp.registry import make_solver

RUN_MODES = ("centralized", "proportional", "distributed")
FAULT_KINDS = ("kill", "freeze", "restart")

ScenarioLike = str | Path | Scenario
Overrides = Sequence[str] | Mapping[str, Any] | None


@dataclass
class RunResult:
    """A run directory and what it holds: ``summary`` (the summary.json dict), ``timeseries``
    (an ``xarray.Dataset`` of every recorded series, dims ``time`` (s) and ``turbine``,
    loaded on first use) and ``dir``."""

    dir: Path
    summary: dict
    _tmp: tempfile.TemporaryDirectory | None = field(default=None, repr=False)
    _ts: Any = field(default=None, repr=False)

    @property
    def timeseries(self):
        """Every series of ``timeseries.nc`` in memory (the file is not held open)."""
        if self._ts is None:
            import xarray as xr

            self._ts = xr.load_dataset(self.dir / "timeseries.nc")
        return self._ts

    @property
    def scenario(self) -> Scenario:
        """The scenario as it ran (``scenario.toml`` of the run directory)."""
        return load_scenario(self.dir / "scenario.toml")

    def keep(self, path: str | Path) -> RunResult:
        """Copy the run directory to ``path`` (which must not exist) and return that result."""
        shutil.copytree(self.dir, path)
        return load_run(path)


def _scenario(scenario: ScenarioLike) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _resolve(scenario: ScenarioLike, *, mode: str | None, duration_s: float | None,
             overrides: Overrides) -> Scenario:
    sc = _scenario(scenario)
    if overrides:
        sc = sc.with_overrides(overrides)
    extra: dict[str, Any] = {}
    if duration_s is not None:
        extra["run.duration_s"] = float(duration_s)
    if mode is not None:
        if mode not in RUN_MODES:
            raise ScenarioError(f"mode = {mode!r} is unknown (allowed: {', '.join(RUN_MODES)})")
        extra["control.mode"] = mode
    return sc.with_overrides(extra) if extra else sc


def parse_faults(faults: Sequence[str | Fault] | None, scenario: Scenario) -> list[Fault]:
    """Faults as the CLI writes them, ``"kill:12@120"``, ``"freeze:5@300:30"``,
    ``"restart:12@400"`` (turbine numbers WT1 = 1 as on the command line, times in simulated
    s), or :class:`Fault` objects."""
    out: list[Fault] = []
    for f in faults or []:
        if isinstance(f, Fault):
            out.append(f)
            continue
        kind, sep, spec = str(f).partition(":")
        if not sep or kind not in FAULT_KINDS:
            raise ScenarioError(f"fault {f!r}: expected KIND:SPEC with KIND one of "
                                f"{', '.join(FAULT_KINDS)}, e.g. 'kill:12@120'")
        try:
            out.append(parse_fault(kind, spec, scenario.plant.turbines.count,  # type: ignore[arg-type]
                                   scenario.run.duration_s))
        except ValueError as err:
            raise ScenarioError(f"fault {f!r}: {err}") from None
    return sorted(out)


def _out_dir(out: str | Path | None) -> tuple[Path, tempfile.TemporaryDirectory | None]:
    if out is not None:
        return Path(out), None
    tmp = tempfile.TemporaryDirectory(prefix="wfdmpc-run-")
    return Path(tmp.name), tmp


def run(scenario: ScenarioLike, *, mode: str | None = None, duration_s: float | None = None,
        set: Overrides = None, out: str | Path | None = None,
        faults: Sequence[str | Fault] | None = None, progress: bool = True,
        monitor_port: int | None = None) -> RunResult:
    """Run ``scenario`` (a built-in name, a TOML path or a :class:`Scenario`) in closed loop.

    ``mode``: centralized, proportional or distributed (default: the scenario's);
    ``duration_s``: the controlled window (simulated s); ``set``: overrides as ``--set`` takes
    them (``["w=1e3"]`` or ``{"w": 1e3, "plant.site.u_inf": 12.0}``); ``out``: the run
    directory (default: a temporary one living as long as the result); ``faults``: see
    :func:`parse_faults` (distributed mode only); ``monitor_port``: start the web monitor with
    a distributed run on http://127.0.0.1:PORT/.
    """
    sc = _resolve(scenario, mode=mode, duration_s=duration_s, overrides=set)
    fault_list = parse_faults(faults, sc)
    run_mode = sc.control.mode
    if run_mode != "distributed" and (fault_list or monitor_port is not None):
        raise ScenarioError("faults and monitor_port need mode='distributed' (there are no "
                            "agent processes otherwise)")
    out_dir, tmp = _out_dir(out)
    if run_mode == "distributed":
        plan = MonitorPlan(monitor_port) if monitor_port is not None else None
        summary = run_distributed(sc, out_dir, progress=progress, faults=fault_list,
                                  monitor=plan)
    else:
        summary = run_closed_loop(sc, out_dir, progress=progress)
    return RunResult(out_dir, summary, tmp)


def load_run(path: str | Path) -> RunResult:
    """The result of a run directory written earlier (by the API or the command line)."""
    path = Path(path)
    summary_path = path / "summary.json"
    if not summary_path.exists():
        raise ScenarioError(f"{path}: not a run directory (no summary.json)")
    return RunResult(path, json.loads(summary_path.read_text()))


@dataclass
class CompareResult:
    """Centralized and distributed runs of one scenario and their metric table
    (``table``: the ``compare.json`` dict; ``markdown``: ``compare.md``)."""

    centralized: RunResult
    distributed: RunResult
    table: dict
    markdown: str
    dir: Path
    _tmp: tempfile.TemporaryDirectory | None = field(default=None, repr=False)


def compare(scenario: ScenarioLike, *, duration_s: float | None = None,
            set: Overrides = None, out: str | Path | None = None,
            progress: bool = True) -> CompareResult:
    """Run ``scenario`` centralized and distributed (same seeds and estimators; only the QP
    solution differs) and tabulate their metrics, as ``wfdmpc compare`` does."""
    out_dir, tmp = _out_dir(out)
    runs = {m: run(scenario, mode=m, duration_s=duration_s, set=set, out=out_dir / m,
                   progress=progress) for m in ("centralized", "distributed")}
    table = compare_table(runs["centralized"].summary, runs["distributed"].summary)
    md = compare_markdown(table)
    write_json_atomic(out_dir / "compare.json", table)
    (out_dir / "compare.md").write_text(md)
    return CompareResult(runs["centralized"], runs["distributed"], table, md, out_dir, tmp)


def solve_qp(instance: str | Path | Mapping[str, Any] | tuple[QPParameters, QPStepData], *,
             method: str = "centralized") -> QPSolution:
    """Solve one farm QP (docs/design.md §4): ``instance`` is a JSON file or dict with the keys of
    :mod:`wfdmpc.qp.instance_json` (e.g. from ``wfdmpc mpc export``), or a
    ``(QPParameters, QPStepData)`` pair; ``method`` one of ``wfdmpc.qp.registry``'s
    (centralized, clarabel, cvxpy, admm). Returns commands ``ct`` (N, M), ``objective`` J (SI),
    ``status`` and solver stats."""
    if isinstance(instance, tuple):
        params, data = instance
    elif isinstance(instance, Mapping):
        params, data = instance_from_dict(dict(instance))
    else:
        params, data = load_instance(instance)
    return make_solver(method, params, data.turbines).solve(data)
