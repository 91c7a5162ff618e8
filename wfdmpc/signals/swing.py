"""Built-in PMU-like frequency: a single-area swing-equation grid with a generation-loss event.

Per unit on the system base (frequency deviation ``Δω = Δf/f0``, powers in pu):

    2H·dΔω/dt   = ΔP_m − ΔP_loss(t) − D·Δω         (swing equation, inertia H in s)
    τ_g·dΔP_m/dt = −Δω/R − ΔP_m                     (governor with droop R, first-order lag)

``ΔP_loss(t)`` steps from 0 to ``loss_pu`` at ``event_time_s`` (lost generation acts like an
equal load step on the remaining units). The system starts in equilibrium at f0. It is linear
and time invariant between events, so it is integrated exactly (matrix exponential, the
event instant splits its sample interval); no time-stepping error. Steady state after the event:
``Δf_ss = −loss/(D + 1/R)·f0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm


@dataclass(frozen=True)
class SwingGrid:
    """Parameters of the single-area grid (see module doc). Frequencies in Hz, times in s."""

    f0_Hz: float = 50.0
    inertia_H_s: float = 5.0
    damping_pu: float = 1.0
    droop_R_pu: float = 0.05
    governor_tau_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("f0_Hz", "inertia_H_s", "droop_R_pu", "governor_tau_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SwingGrid.{name} must be a finite number > 0; got {value}")
        if not (math.isfinite(self.damping_pu) and self.damping_pu >= 0.0):
            raise ValueError(f"SwingGrid.damping_pu must be ≥ 0; got {self.damping_pu}")

    def state_matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(A, B)`` of ``dx/dt = A x + B·ΔP_loss`` with ``x = [Δω, ΔP_m]`` (pu)."""
        two_h, tau = 2.0 * self.inertia_H_s, self.governor_tau_s
        A = np.array([[-self.damping_pu / two_h, 1.0 / two_h],
                      [-1.0 / (self.droop_R_pu * tau), -1.0 / tau]])
        B = np.array([-1.0 / two_h, 0.0])
        return A, B

    def steady_state_deviation_Hz(self, loss_pu: float) -> float:
        """Analytic settled frequency deviation after losing ``loss_pu`` (Hz, negative)."""
        return -loss_pu / (self.damping_pu + 1.0 / self.droop_R_pu) * self.f0_Hz

    def initial_rocof_Hz_per_s(self, loss_pu: float) -> float:
        """Analytic rate of change of frequency just after the event (Hz/s)."""
        return -loss_pu / (2.0 * self.inertia_H_s) * self.f0_Hz

    def frequency_Hz(self, times_s: NDArray[np.float64], event_time_s: float,
                     loss_pu: float) -> NDArray[np.float64]:
        """Exact frequency (Hz) at the uniformly spaced ``times_s`` (shape (K,), step > 0)."""
        t = np.asarray(times_s, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"times_s must be a non-empty 1-D array; got shape {t.shape}")
        dev = np.zeros(t.size)
        after = np.flatnonzero(t >= event_time_s)
        if after.size and loss_pu != 0.0:
            A, B = self.state_matrices()
            dev[after] = self._response_pu(A, B * loss_pu, t[after] - event_time_s)
        return self.f0_Hz * (1.0 + dev)

    @staticmethod
    def _response_pu(A: NDArray[np.float64], b: NDArray[np.float64],
                     elapsed_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δω at the (uniformly spaced) times since a constant input ``b`` switched on at rest."""
        x_ss = -np.linalg.solve(A, b)
        # x(τ) = (I − e^{Aτ}) x_ss from rest; first sample exactly, then the exact one-step map
        out = np.empty(elapsed_s.size)
        e = expm(A * elapsed_s[0]) @ (-x_ss)  # e_k = x_k − x_ss
        out[0] = x_ss[0] + e[0]
        if elapsed_s.size > 1:
            step = elapsed_s[1] - elapsed_s[0]
            if not np.allclose(np.diff(elapsed_s), step, rtol=1e-9, atol=1e-12):
                raise ValueError("times_s must be uniformly spaced")
            phi = expm(A * step)
            for k in range(1, elapsed_s.size):
                e = phi @ e
                out[k] = x_ss[0] + e[0]
        return out


def pmu_frequency_Hz(grid: SwingGrid, times_s: NDArray[np.float64], *, event_time_s: float,
                     loss_pu: float, noise_Hz: float, seed: int) -> NDArray[np.float64]:
    """The grid's frequency at ``times_s`` plus white Gaussian PMU noise (std ``noise_Hz``)."""
    f = grid.frequency_Hz(times_s, event_time_s, loss_pu)
    if noise_Hz > 0.0:
        f = f + np.random.default_rng(seed).normal(0.0, noise_Hz, size=f.size)
    return f
