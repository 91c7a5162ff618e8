"""One recorder for every run that owns a time series (the closed loop, the plant process).

A :class:`RunRecorder` is used as a context manager around the step loop::

    with RunRecorder(out_dir, RUN_SERIES, n, params, base, scenario_toml=...) as rec:
        for t in range(steps):
            rec.record(time_s, record)      # one dict of arrays/floats per step

On entry it writes ``scenario.toml`` (when given), a ``running`` ``summary.json`` with the
provenance, and opens ``timeseries.nc``; every record is appended to the file (a killed run stays
readable) and to an in-memory :class:`History`; every :data:`SUMMARY_EVERY_STEPS` steps the
partial summary (metrics so far, heartbeat) is rewritten; on exit the final summary says
``complete``, ``interrupted`` (KeyboardInterrupt, SIGTERM with ``handle_sigterm``, or fewer steps
than planned) or ``failed`` (any other exception, which propagates).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

import numpy as np

from wfdmpc.io.provenance import provenance
from wfdmpc.io.run_summary import RunSummary, Status, utc_now, write_summary
from wfdmpc.io.timeseries import SeriesSpec, TimeSeriesWriter
from wfdmpc.metrics import summarise
from wfdmpc.qp.instance import QPParameters

SUMMARY_EVERY_STEPS = 25  # how often the partial summary is refreshed during a run


@dataclass
class History:
    """In-memory copy of what was recorded, for the summary (shapes (T, N) or (T,))."""

    names: Sequence[str]
    series: dict[str, list] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.series = {name: [] for name in self.names}

    def add(self, record: dict[str, np.ndarray | float]) -> None:
        for name, value in record.items():
            self.series[name].append(np.array(value, dtype=float, copy=True))

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.series[name])

    @property
    def steps(self) -> int:
        return len(self.series["farm_power_W"])


def loop_metrics(history: History, params: QPParameters) -> dict[str, Any]:
    """The paper's metrics and the loop's timings over the steps recorded (needs ≥ 2 steps)."""
    if history.steps < 2:
        return {}
    out = summarise(
        P_W=history.array("power_W"), F_N=history.array("thrust_N"),
        ct_cmd=history.array("ct_command"), p_ref_W=history.array("p_ref_W"),
        h_s=params.h_s, ct_min=params.ct_min, ct_max=params.ct_max, dct_max=params.dct_max)
    solve = history.array("solve_s")
    out["mpc_solve_s_median"] = float(np.median(solve))
    out["mpc_solve_s_max"] = float(np.max(solve))
    out["plant_step_s_median"] = float(np.median(history.array("plant_step_s")))
    out["farm_power_mean_W"] = float(np.mean(history.array("farm_power_W")))
    out["p_ref_mean_W"] = float(np.mean(history.array("p_ref_W")))
    return out


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM that arrive inside the block are handled after it, by the handlers
    that were in place (Python runs signal handlers between bytecodes of the main thread, so a
    blocking mask is not enough: a signal caught just before would still raise inside)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[tuple[int, FrameType | None]] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        caught.append((signum, frame))

    old: dict[int, Any] = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for signum, frame in caught[:1]:
            handler = old[signum]
            if callable(handler):
                handler(signum, frame)  # e.g. KeyboardInterrupt, or the recorder's SIGTERM
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)


class _Sigterm(KeyboardInterrupt):
    """SIGTERM seen as an interruption of the run (raised by the recorder's handler)."""


class RunRecorder:
    """Writes a run's ``scenario.toml``, ``timeseries.nc`` and ``summary.json`` (see module doc).

    ``base`` holds the run's fixed fields (scenario, mode, turbines, steps_planned, h_s, w, s,
    u_inf_mps, available_power_W); they are also the time series' global attributes.
    ``extra(history)`` returns more summary fields (e.g. the plant process's counters).
    """

    def __init__(self, out_dir: Path, series: Sequence[SeriesSpec], n_turbines: int,
                 params: QPParameters, base: RunSummary, *, scenario_toml: str | None = None,
                 extra: Callable[[History], dict[str, Any]] | None = None,
                 handle_sigterm: bool = False, wall0_s: float | None = None,
                 x_m: Sequence[float] | None = None,
                 y_m: Sequence[float] | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.series, self.n, self.params = list(series), n_turbines, params
        self.base = base.updated(**provenance(), status="running", steps=0)
        self.scenario_toml, self.extra, self.handle_sigterm = scenario_toml, extra, handle_sigterm
        self.history = History([s.name for s in self.series])
        self.status: Status = "running"
        self.summary = self.base
        self._writer: TimeSeriesWriter | None = None
        # wall time is counted from wall0_s (a perf_counter reading, e.g. before the spin-up)
        self._wall0 = time.perf_counter() if wall0_s is None else wall0_s
        self._old_sigterm: Any = None
        self._xy_m = (x_m, y_m)  # hub positions (m), the time series' turbine coordinates

    @property
    def summary_path(self) -> Path:
        return self.out_dir / "summary.json"

    def __enter__(self) -> RunRecorder:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.scenario_toml is not None:
            (self.out_dir / "scenario.toml").write_text(self.scenario_toml)  # what ran, exactly
        now = utc_now()
        self.base = self.base.updated(started_utc=now)
        self._write("running")
        attrs = {k: v for k, v in self.base.to_json_dict().items()
                 if k in _ATTR_FIELDS and v is not None}
        self._writer = TimeSeriesWriter(self.out_dir / "timeseries.nc", self.series, self.n,
                                        attrs=attrs,
                                        x_m=None if self._xy_m[0] is None else list(self._xy_m[0]),
                                        y_m=None if self._xy_m[1] is None else list(self._xy_m[1]))
        if self.handle_sigterm and threading.current_thread() is threading.main_thread():
            self._old_sigterm = signal.signal(signal.SIGTERM, _raise_sigterm)
        return self

    def record(self, time_s: float, record: dict[str, np.ndarray | float]) -> None:
        """Append one step (``time_s``: the time the record describes, s)."""
        assert self._writer is not None, "record() outside 'with RunRecorder(...)'"
        # Ctrl-C or SIGTERM between the two would leave the file one step ahead of the summary
        # (seen: 38 netCDF rows, 37 in summary.json): they wait until both are done
        with _signals_deferred():
            self._writer.append(time_s, record)
            self.history.add(record)
        steps, planned = self.history.steps, self.base.steps_planned
        if steps % SUMMARY_EVERY_STEPS == 0 and (planned is None or steps < planned):
            self._write("running")

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._old_sigterm is not None:
            signal.signal(signal.SIGTERM, self._old_sigterm)
        if exc_type is None:
            planned = self.base.steps_planned
            status: Status = "complete" if planned is None or self.history.steps >= planned \
                else "interrupted"
        elif issubclass(exc_type, KeyboardInterrupt):
            status = "interrupted"
        else:
            status = "failed"
        try:
            if self._writer is not None:
                self._writer.close(status)  # the file's fixed-width run_status, in place
        finally:
            self._write(status)

    def _write(self, status: Status) -> None:
        now = utc_now()
        fields: dict[str, Any] = {"status": status, "steps": self.history.steps,
                                  "wall_s": time.perf_counter() - self._wall0,
                                  "heartbeat_utc": now, **loop_metrics(self.history, self.params)}
        if status != "running":
            fields["ended_utc"] = now
        if self.extra is not None:
            fields.update(self.extra(self.history))
        self.status = status
        self.summary = self.base.updated(**fields)
        write_summary(self.summary_path, self.summary)


# the fixed fields that also go into timeseries.nc as global attributes
_ATTR_FIELDS = ("scenario", "mode", "turbines", "steps_planned", "h_s", "w", "s", "u_inf_mps",
                "available_power_W")


def _raise_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Sigterm(f"signal {signum}")
