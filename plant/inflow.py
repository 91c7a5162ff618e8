"""Time-varying inflow: u(y, t) = u_inf + σ z(y, t), σ = turbulence_intensity · u_inf.

``z`` is a stationary Gaussian field with unit variance at every node, correlated across y with
``exp(-|Δy| / L)`` (L = turbulence_length_m) and in time with ``exp(-|Δt| / T)``
(T = turbulence_time_s): an AR(1) update ``z ← a z + sqrt(1 - a²) C ξ`` with ``a = exp(-h/T)``,
``C`` the Cholesky factor of the lateral correlation and ``ξ`` white noise from a seeded PCG64.
The same seed gives the same sequence; the generator state is part of a plant snapshot.
The lateral inflow v stays at v_inf.
"""

from __future__ import annotations

import json
import math

import numpy as np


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
