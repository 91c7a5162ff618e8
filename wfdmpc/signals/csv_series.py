"""Time series from CSV files: the dispatch command (time_s, power_W) and the measured frequency
(time_s, frequency_Hz). The only module of :mod:`wfdmpc.signals` that touches files.

Format: two comma-separated columns per line. A header line is optional; if the first data-like
line is not two numbers it is taken as a header and must name the columns exactly
(``time_s,power_W`` or ``time_s,frequency_Hz``, surrounding spaces ignored). Blank lines and lines
starting with ``#`` are ignored. Time must be finite and strictly increasing, values finite and
in the allowed range, and the series must cover the whole run ``[0, duration_s]``. Values between
samples are interpolated linearly (:func:`interpolate`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from wfdmpc.config.base import UsageError
from wfdmpc.config.files import read_user_text

TIME_COLUMN = "time_s"


class SignalFileError(UsageError):
    """A signal CSV was refused. The message names the file, the line and what is wrong."""


@dataclass(frozen=True)
class TimeSeries:
    """A validated series: ``times_s`` strictly increasing, shape (K,), ``values`` shape (K,)."""

    path: str
    column: str
    times_s: NDArray[np.float64]
    values: NDArray[np.float64]
    first_line: int  # line numbers (1-based) of the first and last samples, for messages
    last_line: int


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def load_series_csv(path: str | Path, value_column: str, *,
                    lower: float = -math.inf, upper: float = math.inf) -> TimeSeries:
    """Read and validate a two-column CSV (see module doc); values must lie in [lower, upper]."""
    where = str(path)
    try:
        text = read_user_text(path, f"{value_column} signal file (CSV)")
    except UsageError as err:
        raise SignalFileError(str(err)) from None
    times: list[float] = []
    values: list[float] = []
    lines: list[int] = []
    seen_data = False
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if len(cells) != 2:
            raise SignalFileError(f"{where}, line {lineno}: expected 2 columns "
                                  f"({TIME_COLUMN}, {value_column}); got {len(cells)}")
        t, v = _number(cells[0]), _number(cells[1])
        if not seen_data and (t is None or v is None):
            if [c.lower() for c in cells] != [TIME_COLUMN.lower(), value_column.lower()]:
                raise SignalFileError(
                    f"{where}, line {lineno}: header must be '{TIME_COLUMN},{value_column}'; "
                    f"got '{','.join(cells)}'")
            seen_data = True
            continue
        seen_data = True
        if t is None or v is None:
            bad = cells[0] if t is None else cells[1]
            raise SignalFileError(f"{where}, line {lineno}: '{bad}' is not a number")
        if not math.isfinite(t):
            raise SignalFileError(f"{where}, line {lineno}: {TIME_COLUMN} is not finite ({t})")
        if not math.isfinite(v):
            raise SignalFileError(f"{where}, line {lineno}: {value_column} is not finite ({v})")
        if not lower <= v <= upper:
            raise SignalFileError(f"{where}, line {lineno}: {value_column} = {v:g} is outside "
                                  f"the allowed range [{lower:g}, {upper:g}]")
        if times and t <= times[-1]:
            raise SignalFileError(f"{where}, line {lineno}: {TIME_COLUMN} must be strictly "
                                  f"increasing; {t:g} follows {times[-1]:g}")
        times.append(t)
        values.append(v)
        lines.append(lineno)
    if len(times) < 2:
        raise SignalFileError(f"{where}: needs at least 2 samples of ({TIME_COLUMN}, "
                              f"{value_column}); got {len(times)}")
    return TimeSeries(where, value_column, np.array(times), np.array(values), lines[0], lines[-1])


def check_coverage(series: TimeSeries, start_s: float, end_s: float) -> None:
    """Refuse a series that does not cover ``[start_s, end_s]`` (no extrapolation)."""
    tol = 1e-9 * max(1.0, abs(end_s))
    first, last = float(series.times_s[0]), float(series.times_s[-1])
    if first > start_s + tol:
        raise SignalFileError(f"{series.path}, line {series.first_line}: {TIME_COLUMN} starts at "
                              f"{first:g} s but the run starts at {start_s:g} s "
                              "(the file must cover the whole run)")
    if last < end_s - tol:
        raise SignalFileError(f"{series.path}, line {series.last_line}: {TIME_COLUMN} ends at "
                              f"{last:g} s but the run lasts until {end_s:g} s "
                              "(the file must cover the whole run)")


def interpolate(series: TimeSeries, t_s: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Linear interpolation of the series at ``t_s`` (held flat outside its time span)."""
    return np.interp(np.asarray(t_s, dtype=float), series.times_s, series.values)
