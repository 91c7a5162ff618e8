"""What a monitor knows about one run: the farm's latest state and the per-step series.

Pure bookkeeping (no bus, no files, no web): a live bus role or a replay of a run directory
feeds it events, the web server reads :meth:`MonitorState.snapshot` (the ``/api/state`` JSON)
and :meth:`MonitorState.series_since` (new points of every plot). All methods are thread-safe:
the feeder runs on its own thread, the web server on the event loop.

Turbine status: ``alive`` (its agent's liveliness token is present and it is not frozen),
``frozen`` (a freeze fault until its thaw) or ``dropped`` (token gone, or left out of the last
ADMM step while the run goes on). Turbine ids are zero-based, as everywhere on the bus.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

# every plot's columns; one place, shared by the feeders and the web page
SERIES_COLUMNS: dict[str, tuple[str, ...]] = {
    "power": ("time_s", "farm_power_W"),  # measured farm power at time_s
    "reference": ("time_s", "p_ref_W"),  # P_ref(time_s) (eq. 5)
    "admm": ("step", "iterations", "primal_residual", "dual_residual"),
    "gap": ("step", "max_ct_gap"),  # distributed vs centralized, max |Δc|
    "wall": ("step", "step_wall_s"),  # wall time of the whole control step
    "admm_wall": ("step", "admm_wall_s"),  # wall time of the step's ADMM
    "traffic": ("wall_s", "messages_per_s"),  # bus messages per second seen by the monitor
    "events": ("step", "time_s", "turbine", "fault", "text"),  # fault events as they came
}
MAX_POINTS = 20_000  # per series: about 5.5 hours at h = 1 s, whatever the run length
STATUSES = ("alive", "frozen", "dropped")


@dataclass(frozen=True)
class FarmLayout:
    """Turbine positions (m), shapes (N,); ``h_s`` the control period, ``budget_s`` the
    real-time budget of one step (wall seconds; = h_s at real time)."""

    x_m: np.ndarray
    y_m: np.ndarray
    h_s: float
    budget_s: float
    name: str = ""

    @property
    def n(self) -> int:
        return int(self.x_m.size)


class MonitorState:
    """The latest farm state and bounded per-step series of one run."""

    def __init__(self, layout: FarmLayout) -> None:
        n = layout.n
        self.layout = layout
        self._lock = threading.Lock()
        self.step: int | None = None
        self.time_s: float | None = None
        self.ct = np.full(n, np.nan)
        self.power_W = np.full(n, np.nan)
        self.thrust_N = np.full(n, np.nan)
        self.token = np.ones(n, dtype=bool)  # liveliness token present
        self.frozen = np.zeros(n, dtype=bool)
        self.in_admm = np.ones(n, dtype=bool)  # in the last decided ADMM step's live set
        self.p_ref_W: float | None = None  # P_ref at the time of the latest farm power
        self._p_ref_at: dict[float, float] = {}
        self.farm_power_W: float | None = None
        self.admm_iterations: int | None = None
        self.max_ct_gap: float | None = None
        self.finished = False
        self._series: dict[str, deque[tuple]] = {
            k: deque(maxlen=MAX_POINTS) for k in SERIES_COLUMNS}
        self._count = dict.fromkeys(SERIES_COLUMNS, 0)  # points ever appended per series
        self._meas_step: int | None = None
        self._meas_seen = np.zeros(n, dtype=bool)
        self._meas = np.full((3, n), np.nan)  # power_W, thrust_N, ct of the step coming in
        self._last_step_wall: float | None = None

    # ---- feeding -----------------------------------------------------------------------
    def _add(self, series: str, *row: object) -> None:
        self._series[series].append(row)
        self._count[series] += 1

    def on_step(self, step: int, wall_s: float) -> None:
        """The plant announced step ``step`` at wall time ``wall_s`` (the step clock)."""
        with self._lock:
            if self._last_step_wall is not None and self.step is not None and step > self.step:
                per_step = (wall_s - self._last_step_wall) / (step - self.step)
                self._add("wall", self.step, per_step)
            self._last_step_wall = wall_s
            self.step = step

    def on_measurement(self, step: int, turbine: int, power_W: float, thrust_N: float,
                       ct: float) -> None:
        """Turbine ``turbine`` measured at the start of step ``step`` (time step·h). A step's
        values are shown together, once all turbines are in (or the next step begins)."""
        if not 0 <= turbine < self.layout.n:
            return
        with self._lock:
            if self._meas_step != step:
                self._close_power_step()
                self._meas_step = step
                self._meas_seen[:] = False
            self._meas[:, turbine] = power_W, thrust_N, ct
            self._meas_seen[turbine] = True
            if self._meas_seen.all():
                self._close_power_step()

    def _close_power_step(self) -> None:
        """Show the measurement step in progress (once), and record its farm power."""
        if self._meas_step is None or not self._meas_seen.any():
            return
        seen = self._meas_seen
        self.power_W[seen], self.thrust_N[seen], self.ct[seen] = self._meas[:, seen]
        t_s = self._meas_step * self.layout.h_s
        # the farm's power once every turbine has been measured; before (the monitor joined in
        # the middle of a step's measurements) a partial sum would pass for the farm's
        complete = bool(np.isfinite(self.power_W).all())
        self.farm_power_W = float(np.sum(self.power_W)) if complete else None
        self.time_s = t_s
        if self.farm_power_W is not None:
            self._add("power", t_s, self.farm_power_W)
        self.p_ref_W = self._p_ref_at.get(round(t_s, 9))  # unknown at t = 0 (k = 1..M only)
        self._meas_seen[:] = False
        self._meas_step = None

    def on_reference(self, time_s: float, p_ref_W: float) -> None:
        """P_ref at ``time_s`` (eq. 5 at the step's own time t0)."""
        with self._lock:
            self._add("reference", time_s, p_ref_W)
            self._p_ref_at[round(time_s, 9)] = p_ref_W
            # the reference role answers the plant's step announcement, so P_ref(t0) often
            # arrives after the measurements of t0 it belongs with (they come in one burst)
            if self.time_s is not None and round(self.time_s, 9) == round(time_s, 9):
                self.p_ref_W = p_ref_W
            if len(self._p_ref_at) > 64:
                self._p_ref_at.pop(next(iter(self._p_ref_at)))

    def on_record(self, step: int, time_s: float, power_W: np.ndarray, thrust_N: np.ndarray,
                  ct: np.ndarray, p_ref_W: float, step_wall_s: float) -> None:
        """One recorded step of a run directory (replay): plant outputs at ``time_s``."""
        with self._lock:
            self.step, self.time_s = step, time_s
            self.power_W[:], self.thrust_N[:], self.ct[:] = power_W, thrust_N, ct
            self.farm_power_W = float(np.sum(power_W))
            self.p_ref_W = float(p_ref_W)
            self._add("power", time_s, self.farm_power_W)
            self._add("reference", time_s, self.p_ref_W)
            self._add("wall", step, step_wall_s)

    def on_admm_done(self, step: int, iterations: int, live: list[int]) -> None:
        """The aggregator decided step ``step`` over the turbines ``live``."""
        with self._lock:
            self.admm_iterations = iterations
            self.in_admm[:] = False
            self.in_admm[[i for i in live if 0 <= i < self.layout.n]] = True

    def on_verification(self, step: int, iterations: int, primal_residual: float,
                        dual_residual: float, max_ct_gap: float | None,
                        admm_wall_s: float) -> None:
        """ADMM statistics of step ``step`` and (if verified) its gap to the centralized QP."""
        with self._lock:
            self.admm_iterations = iterations
            self._add("admm", step, iterations, primal_residual, dual_residual)
            if max_ct_gap is not None and np.isfinite(max_ct_gap):
                self.max_ct_gap = float(max_ct_gap)
                self._add("gap", step, self.max_ct_gap)
            self._add("admm_wall", step, admm_wall_s)

    def on_liveness(self, turbine: int, alive: bool) -> None:
        """An agent's token came or went; departures after the run's end are not faults."""
        if 0 <= turbine < self.layout.n:
            with self._lock:
                if self.finished and not alive:
                    return
                self.token[turbine] = alive
                if alive:
                    self.in_admm[turbine] = True  # it joins at the next step it opens

    def on_fault(self, step: int, turbine: int, fault: str, duration_s: float = 0.0) -> None:
        """A fault event (kill, freeze, thaw, restart) of turbine ``turbine``'s agent."""
        if not 0 <= turbine < self.layout.n:
            return
        with self._lock:
            if fault == "freeze":
                self.frozen[turbine] = True
            elif fault in ("thaw", "restart"):
                self.frozen[turbine] = False
            if fault == "kill":
                self.token[turbine] = False
            who = f"WT{turbine + 1} (turbine {turbine})"
            text = {"kill": f"{who} agent killed",
                    "freeze": f"{who} agent frozen for {duration_s:g} s",
                    "thaw": f"{who} agent thawed",
                    "restart": f"{who} agent restarted"}.get(fault, f"{who}: {fault}")
            self._add("events", step, step * self.layout.h_s, turbine, fault, text)

    def on_traffic(self, wall_s: float, messages_per_s: float) -> None:
        with self._lock:
            self._add("traffic", wall_s, messages_per_s)

    def finish(self) -> None:
        with self._lock:
            self._close_power_step()
            self.finished = True

    # ---- reading -----------------------------------------------------------------------
    def status(self) -> list[str]:
        """Per turbine: ``alive``, ``frozen`` or ``dropped`` (see the module docstring)."""
        with self._lock:
            return self._status()

    def _status(self) -> list[str]:
        out = []
        for i in range(self.layout.n):
            if self.frozen[i]:
                out.append("frozen")
            elif not self.token[i] or not self.in_admm[i]:
                out.append("dropped")
            else:
                out.append("alive")
        return out

    def snapshot(self) -> dict:
        """The ``GET /api/state`` JSON (SI units; ``null`` where nothing has arrived yet).

        ``step``: the latest control step (announced live, recorded in a replay); ``time_s``:
        the simulated time of the turbine values, ``farm_power_W`` and ``p_ref_W`` (live: the
        measurements at the start of ``step``, t = step·h; replay: the end of the step's
        record, t = (step + 1)·h)."""
        with self._lock:
            status = self._status()
            x, y = self.layout.x_m, self.layout.y_m
            turbines = [{"turbine": i, "x_m": float(x[i]), "y_m": float(y[i]),
                         "ct": _num(self.ct[i]), "power_W": _num(self.power_W[i]),
                         "thrust_N": _num(self.thrust_N[i]), "alive": status[i] == "alive"}
                        for i in range(self.layout.n)]
            return {
                "step": self.step, "time_s": self.time_s,
                "live_agents": [i for i, s in enumerate(status) if s == "alive"],
                "farm_power_W": self.farm_power_W, "p_ref_W": self.p_ref_W,
                "admm_iterations": self.admm_iterations,
                "max_ct_gap_vs_centralized": self.max_ct_gap, "turbines": turbines,
            }

    def turbine_columns(self) -> dict[str, list]:
        """Columns of the farm map: positions, values and status per turbine."""
        with self._lock:
            return {"turbine": list(range(self.layout.n)), "x_m": self.layout.x_m.tolist(),
                    "y_m": self.layout.y_m.tolist(), "ct": self.ct.tolist(),
                    "power_W": self.power_W.tolist(), "thrust_N": self.thrust_N.tolist(),
                    "status": self._status()}

    def series_since(self, cursors: dict[str, int]) -> tuple[dict[str, dict[str, list]],
                                                             dict[str, int]]:
        """New points of every series since ``cursors`` (points seen per series); returns the
        columns to append and the new cursors. Points that fell out of the bounded buffer are
        skipped (the plot shows the latest MAX_POINTS)."""
        out: dict[str, dict[str, list]] = {}
        new_cursors = {}
        with self._lock:
            for name, cols in SERIES_COLUMNS.items():
                total, buf = self._count[name], self._series[name]
                seen = cursors.get(name, 0)
                fresh = min(total - seen, len(buf))
                new_cursors[name] = total
                if fresh <= 0:
                    continue
                rows = list(buf)[len(buf) - fresh:]
                out[name] = {c: [r[j] for r in rows] for j, c in enumerate(cols)}
        return out, new_cursors


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None
