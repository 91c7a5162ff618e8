"""The farm's grid reference: P_cmd and f_meas combined by the frequency block into P_ref.

:class:`GridReference` is what the closed loop uses. It precomputes the whole window once on the
PMU grid ``t_k = k / sample_Hz`` (cheap: 9 001 samples for 900 s at 10 Hz) and then only samples:

- ``f_meas`` and the filtered ``df/dt`` are read at the latest PMU sample at or before ``t``
  (what a controller reading the newest PMU message sees; causal);
- ``P_cmd`` is evaluated at ``t`` itself (built-in: the held RegD-like value; CSV: linear
  interpolation).

The MPC may only use causal information: :meth:`GridReference.horizon` returns P_ref held at its
value at ``t`` for every k = 1..M, because the future frequency is unknown. With
``horizon_preview = "oracle"`` it returns the true future ``P_ref(t + k·h)`` instead (non-causal,
for comparisons with the paper's offline reference); times past the end of the window take the
value at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from wfdmpc.config.reference import MAX_REFERENCE_W, ReferenceConfig
from wfdmpc.signals.csv_series import TimeSeries, check_coverage, interpolate, load_series_csv
from wfdmpc.signals.frequency_block import filtered_derivative, reference_power_W
from wfdmpc.signals.regd import held_value, regd_like_signal
from wfdmpc.signals.swing import SwingGrid, pmu_frequency_Hz

# A CSV frequency outside f0·[1 − x, 1 + x] is refused: it is almost surely in the wrong unit.
_FREQUENCY_CSV_BAND = 0.2


@dataclass(frozen=True)
class ReferenceSample:
    """The grid signals at one instant (SI: W, Hz, Hz/s)."""

    t_s: float
    p_ref_W: float
    p_cmd_W: float
    f_meas_Hz: float
    dfdt_Hz_per_s: float


def _resolve(source: str, base_dir: Path | None) -> Path:
    path = Path(source)
    return path if path.is_absolute() or base_dir is None else base_dir / path


class GridReference:
    """P_ref(t) over a window ``[0, duration_s]`` (run plus preview; see module doc)."""

    def __init__(self, cfg: ReferenceConfig, *, duration_s: float, h_s: float,
                 pmu_f_Hz: NDArray[np.float64], p_cmd: TimeSeries | None,
                 regd: NDArray[np.float64] | None, available_power_W: float) -> None:
        fc = cfg.frequency
        self.cfg = cfg
        self.duration_s = duration_s
        self.h_s = h_s
        self.pmu_dt_s = 1.0 / fc.sample_Hz
        self.pmu_times_s = np.arange(pmu_f_Hz.size) * self.pmu_dt_s
        self.f_meas_Hz = pmu_f_Hz
        self.dfdt_Hz_per_s = filtered_derivative(pmu_f_Hz, self.pmu_dt_s, fc.derivative_tau_s)
        self._p_cmd_csv = p_cmd
        self._regd = regd
        self.available_power_W = available_power_W

    @classmethod
    def for_scenario(cls, scenario, available_power_W: float) -> GridReference:
        """The reference of a scenario's controlled window, with the horizon's preview margin
        (the one place every role — closed loop, plant, reference process — builds it)."""
        h = scenario.plant.time.h
        return cls.from_config(scenario.reference, duration_s=scenario.run.duration_s, h_s=h,
                               available_power_W=available_power_W,
                               preview_s=(scenario.control.horizon + 1) * h)

    @classmethod
    def from_config(cls, cfg: ReferenceConfig, *, duration_s: float, h_s: float,
                    available_power_W: float, base_dir: Path | None = None,
                    preview_s: float = 0.0) -> GridReference:
        """Build the signals of a run of ``duration_s`` with control step ``h_s``.

        ``available_power_W`` is the farm's greedy (available) power, used by the built-in
        command. Relative CSV paths are resolved against ``base_dir`` (e.g. the scenario file's
        folder) when given, else against the working directory. ``preview_s`` extends the
        window that may be queried past the run (e.g. ``(M + 1)·h`` for the last horizon and
        the last recorded sample): built-in signals simply continue, CSV files must still only
        cover ``[0, duration_s]`` and are held at their last value after it.
        """
        for name, value in (("duration_s", duration_s), ("h_s", h_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0; got {value}")
        if not (math.isfinite(preview_s) and preview_s >= 0.0):
            raise ValueError(f"preview_s must be a finite number ≥ 0 s; got {preview_s}")
        run_s = duration_s
        duration_s = run_s + preview_s  # the window that can be queried
        if not (math.isfinite(available_power_W) and available_power_W >= 0.0):
            raise ValueError(f"available_power_W must be a finite number ≥ 0 W; got "
                             f"{available_power_W}")
        fc, pc = cfg.frequency, cfg.power_command
        n_pmu = math.ceil(duration_s * fc.sample_Hz - 1e-9) + 1  # covers t = duration_s
        pmu_times = np.arange(n_pmu) / fc.sample_Hz
        if fc.source == "nominal":
            pmu_f = np.full(n_pmu, fc.f0_Hz)
        elif fc.source == "builtin":
            grid = SwingGrid(fc.f0_Hz, fc.inertia_H_s, fc.damping_pu, fc.droop_R_pu,
                             fc.governor_tau_s)
            pmu_f = pmu_frequency_Hz(grid, pmu_times, event_time_s=fc.event_time_s,
                                     loss_pu=fc.loss_pu, noise_Hz=fc.noise_Hz, seed=fc.seed)
        else:
            series = load_series_csv(
                _resolve(fc.source, base_dir), "frequency_Hz",
                lower=fc.f0_Hz * (1.0 - _FREQUENCY_CSV_BAND),
                upper=fc.f0_Hz * (1.0 + _FREQUENCY_CSV_BAND))
            check_coverage(series, 0.0, run_s)
            pmu_f = interpolate(series, pmu_times)
        p_cmd: TimeSeries | None = None
        regd: NDArray[np.float64] | None = None
        if pc.source == "builtin":
            regd = regd_like_signal(math.ceil(duration_s / pc.hold_s - 1e-9) + 1,
                                    hold_s=pc.hold_s, bandwidth_Hz=pc.bandwidth_Hz, seed=pc.seed)
        else:
            p_cmd = load_series_csv(_resolve(pc.source, base_dir), "power_W", lower=0.0,
                                    upper=MAX_REFERENCE_W)
            check_coverage(p_cmd, 0.0, run_s)
        return cls(cfg, duration_s=duration_s, h_s=h_s, pmu_f_Hz=pmu_f, p_cmd=p_cmd,
                   regd=regd, available_power_W=available_power_W)

    # ---- vectorised evaluation -------------------------------------------------------------

    def _check_times(self, t: NDArray[np.float64]) -> None:
        tol = 1e-9 * max(1.0, self.duration_s)
        if t.size and (not np.all(np.isfinite(t)) or t.min() < -tol
                       or t.max() > self.duration_s + tol):
            raise ValueError(f"t_s must lie in the window [0, {self.duration_s:g}] s; got "
                             f"[{t.min():g}, {t.max():g}]")

    def p_cmd_W(self, t_s: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Dispatch command P_cmd (W) at ``t_s`` (any shape)."""
        t = np.asarray(t_s, dtype=float)
        self._check_times(t)
        if self._regd is not None:
            pc = self.cfg.power_command
            r = held_value(self._regd, t, pc.hold_s)
            return self.available_power_W * (pc.base_fraction + pc.band_fraction * r)
        assert self._p_cmd_csv is not None
        return interpolate(self._p_cmd_csv, t)

    def _pmu_index(self, t: NDArray[np.float64]) -> NDArray[np.intp]:
        # latest PMU sample at or before t (tolerance: t = k·dt in floating point is sample k)
        idx = np.floor(t / self.pmu_dt_s + 1e-6).astype(np.intp)
        return np.clip(idx, 0, self.f_meas_Hz.size - 1)

    def series(self, t_s: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """All signals at the times ``t_s`` (shape (K,)): keys as in :class:`ReferenceSample`."""
        t = np.asarray(t_s, dtype=float)
        self._check_times(t)
        idx = self._pmu_index(t)
        f, dfdt = self.f_meas_Hz[idx], self.dfdt_Hz_per_s[idx]
        p_cmd = self.p_cmd_W(t)
        fc = self.cfg.frequency
        p_ref = reference_power_W(p_cmd, f, dfdt, f0_Hz=fc.f0_Hz,
                                  K_D_W_per_Hz=fc.K_D_W_per_Hz, K_I_Ws_per_Hz=fc.K_I_Ws_per_Hz)
        return {"t_s": t, "p_ref_W": p_ref, "p_cmd_W": p_cmd, "f_meas_Hz": f,
                "dfdt_Hz_per_s": dfdt}

    # ---- what the closed loop calls --------------------------------------------------------

    def at(self, t_s: float) -> ReferenceSample:
        """The signals at ``t_s`` (0 ≤ t_s ≤ duration_s)."""
        s = self.series(np.array([t_s]))
        return ReferenceSample(float(t_s), float(s["p_ref_W"][0]), float(s["p_cmd_W"][0]),
                               float(s["f_meas_Hz"][0]), float(s["dfdt_Hz_per_s"][0]))

    def horizon(self, t_s: float, M: int, h_s: float | None = None) -> NDArray[np.float64]:
        """P_ref (W, shape (M,)) the MPC uses for k = 1..M from time ``t_s`` (see module doc)."""
        if M < 1:
            raise ValueError(f"M must be ≥ 1; got {M}")
        step = self.h_s if h_s is None else h_s
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f"h_s must be a finite number > 0; got {h_s}")
        if self.cfg.horizon_preview == "hold":
            return np.full(M, self.at(t_s).p_ref_W)
        self._check_times(np.array([t_s]))
        future = np.minimum(t_s + step * np.arange(1, M + 1), self.duration_s)
        return self.series(future)["p_ref_W"]
