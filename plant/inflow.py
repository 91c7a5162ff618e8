"""Time-varying inflow: u(y, t) = u_inf + σ z(y, t), σ = turbulence_intensity · u_inf.

``z`` is a stationary Gaussian field with unit variance at every node, correlated across y with
``exp(-|Δy| / L)`` (L = turbulence_length_m) and in time with ``exp(-|Δt| / T)``
(T = turbulence_time_s): an AR(1) update ``z ← a z + sqrt(1 - a²) C ξ`` with ``a = exp(-h/T)``,
``C`` the Cholesky factor of the lateral correlation and ``ξ`` white noise from a seeded PCG64.
The same seed gives the same sequence; the generator state is part of a plant snapshot.
The lateral inflow v stays at v_inf.

:class:`MeasuredInflow`: a measured mean inflow speed ``u_mean(t)`` from a CSV file (columns
``time_s, u_mps``, validated like the P_cmd and frequency files) replaces the constant u_inf;
the turbulence above rides on it, scaled with it (σ = TI · u_mean(t)).
"""

from __future__ import annotations

import json
import math

import numpy as np

from wfdmpc.signals.csv_series import SignalFileError, TimeSeries, load_series_csv

INFLOW_COLUMN = "u_mps"
INFLOW_MAX_MPS = 40.0  # as SiteConfig.u_inf


class InflowTurbulence:
    """Seeded, correlated inflow fluctuations on the nodes ``y_m`` (m), one step of ``h_s``."""

    def __init__(self, y_m: np.ndarray, u_mean_mps: float, intensity: float, time_s: float,
                 length_m: float, seed: int, h_s: float) -> None:
        self.u_mean_mps = u_mean_mps
        self.sigma_mps = intensity * u_mean_mps
        self.a = math.exp(-h_s / time_s)
        corr = np.exp(-np.abs(y_m[:, None] - y_m[None, :]) / length_m)
        self._chol = np.linalg.cholesky(corr)
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self.z = self._chol @ self._rng.standard_normal(len(y_m))  # stationary start

    def advance(self) -> None:
        xi = self._rng.standard_normal(len(self.z))
        self.z = self.a * self.z + math.sqrt(1.0 - self.a**2) * (self._chol @ xi)

    def u_mps(self) -> np.ndarray:
        return self.u_mean_mps + self.sigma_mps * self.z

    def state(self) -> dict[str, np.ndarray]:
        rng = json.dumps(self._rng.bit_generator.state).encode()
        return {"inflow_z": self.z.copy(), "inflow_rng": np.frombuffer(rng, dtype=np.uint8).copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.z = np.array(state["inflow_z"], dtype=float)
        self._rng.bit_generator.state = json.loads(bytes(state["inflow_rng"]).decode())


class MeasuredInflow:
    """Mean inflow speed (m/s) from a measured series; series time 0 is the start of the
    controlled window, i.e. plant time ``spinup_s`` (earlier: the first value, held)."""

    def __init__(self, series: TimeSeries, spinup_s: float) -> None:
        self.series = series
        self.spinup_s = spinup_s

    @classmethod
    def from_csv(cls, path: str, spinup_s: float) -> MeasuredInflow:
        series = load_series_csv(path, INFLOW_COLUMN, lower=0.0, upper=INFLOW_MAX_MPS)
        if series.times_s[0] > 1e-9:
            raise SignalFileError(f"{path}, line {series.first_line}: time_s starts at "
                                  f"{series.times_s[0]:g} s but the run starts at 0 s "
                                  "(the file must cover the whole run)")
        return cls(series, spinup_s)

    def u_mps(self, plant_time_s: float) -> float:
        """u_mean at plant time ``plant_time_s``; past the file's end is refused by name."""
        t = max(plant_time_s - self.spinup_s, 0.0)
        last = float(self.series.times_s[-1])
        if t > last + 1e-9 * max(1.0, last):
            raise SignalFileError(f"{self.series.path}, line {self.series.last_line}: time_s "
                                  f"ends at {last:g} s but the run reached {t:g} s (the file "
                                  "must cover the whole run)")
        return float(np.interp(t, self.series.times_s, self.series.values))
