"""Ambient turbulence that reaches every rotor: a frozen field convected through the farm.

The paper (Zhong et al.) adds turbulence of intensity σ = 0.1 and speaks of Taylor turbulence.
Fed in at the inflow boundary only, the fluctuations are damped by the 2-D solver within one or
two rows (docs/design.md §2), so here the ambient field is superposed on the resolved flow at
each rotor instead, as dynamic-wake-meandering and FAST.Farm-style ambient inflow do: the
resolved wake deficits still come from the solver, the ambient eddies are convected unchanged
(Taylor's frozen turbulence hypothesis, convection speed U_c = u_inf).

Field: ``u'(y, x, t) = g(y, t − x / U_c)``, ``g`` a stationary Gaussian process on the lateral
grid nodes, synthesised once per seed by the spectral method (Veers, Sandia SAND88-0152, 1988):

- one-sided Kaimal spectrum of the longitudinal component (IEC 61400-1 Ed. 3, 2005, Annex B,
  eq. B.12): ``S(f) = σ² (4 L_u / U) / (1 + 6 f L_u / U)^(5/3)``, ``L_u`` = 8.1 Λ₁ = 340.2 m
  for hub heights above 60 m (Λ₁ = 42 m);
- lateral coherence, IEC exponential model (eq. B.14):
  ``Coh(Δy, f) = exp(−a sqrt((f Δy / U)² + (0.12 Δy / L_c)²))``, a = 12, L_c = 8.1 Λ₁;
- resolved band: f = k / T_period, k = 1 .. n/2 − 1 at the plant step h (0.5 Hz at h = 1 s);
  the spectrum is scaled so that the band holds the whole variance σ² (σ = intensity · u_inf),
  i.e. the intensity is that of the resolved signal, as an inflow with σ = 0.1 is;
- per frequency the complex amplitudes are correlated across y by the Cholesky factor of the
  coherence matrix; an inverse real FFT gives ``g`` on ``T_period / h`` samples (periodic).

Only the hub-height plane exists in this 2-D model: the vertical extent of the rotor, and the
extra averaging it would bring, are not represented. A rotor at x samples ``g`` at its rows with
the delay x / U_c (linear interpolation in time, periodic wrap).
"""

from __future__ import annotations

import math

import numpy as np

from wfdmpc.config.ambient import AmbientConfig

COHERENCE_LENGTH_FACTOR = 0.12  # IEC 61400-1 Ed. 3, eq. B.14: the 0.12 Δy / L_c term


def kaimal_spectrum(f_Hz: np.ndarray, sigma_mps: float, length_m: float,
                    u_mean_mps: float) -> np.ndarray:
    """One-sided Kaimal spectrum S(f) ((m/s)²/Hz) of the longitudinal component (IEC B.12)."""
    n = f_Hz * length_m / u_mean_mps
    return sigma_mps**2 * (4.0 * length_m / u_mean_mps) / (1.0 + 6.0 * n) ** (5.0 / 3.0)


def iec_coherence(dy_m: np.ndarray, f_Hz: float, u_mean_mps: float, decrement: float,
                  length_m: float) -> np.ndarray:
    """IEC exponential coherence (dimensionless) for separations ``dy_m`` at frequency f."""
    return np.exp(-decrement * np.sqrt((f_Hz * dy_m / u_mean_mps) ** 2
                                       + (COHERENCE_LENGTH_FACTOR * dy_m / length_m) ** 2))


def field_length(cfg: AmbientConfig, h_s: float) -> int:
    """Samples n_t of the periodic field: round(period_s / h_s), at least 8, made even (the
    Nyquist bin is dropped: there is no phase to draw for it)."""
    n_t = max(round(cfg.period_s / h_s), 8)
    return n_t + n_t % 2


def synthesise(y_m: np.ndarray, u_mean_mps: float, sigma_mps: float, cfg: AmbientConfig,
               h_s: float, seed: int) -> np.ndarray:
    """The periodic field ``g`` (m/s), shape (n_t, len(y_m)), n_t = :func:`field_length`."""
    n_t = field_length(cfg, h_s)
    f = np.fft.rfftfreq(n_t, h_s)
    df = f[1]
    band = slice(1, n_t // 2)  # no mean, no Nyquist
    S = kaimal_spectrum(f[band], sigma_mps, cfg.integral_length_m, u_mean_mps)
    S *= sigma_mps**2 / (np.sum(S) * df)  # the resolved band carries σ²
    dy = np.abs(y_m[:, None] - y_m[None, :])
    rng = np.random.Generator(np.random.PCG64(seed))
    coeff = np.zeros((f.size, y_m.size), dtype=complex)
    jitter = 1e-10 * np.eye(y_m.size)  # coherence matrices are PSD; keep Cholesky defined
    for k, fk in enumerate(f[band], start=band.start):
        chol = np.linalg.cholesky(iec_coherence(dy, fk, u_mean_mps, cfg.coherence_decrement,
                                                cfg.coherence_length_m) + jitter)
        z = (rng.standard_normal(y_m.size) + 1j * rng.standard_normal(y_m.size)) / math.sqrt(2)
        # irfft(X)[t] = (1/n)(... + 2 Re X_k e^{iωt}); E|X_k/n|² = S_k df / 2 gives var S_k df
        coeff[k] = n_t * math.sqrt(S[k - band.start] * df / 2.0) * (chol @ z)
    return np.fft.irfft(coeff, n=n_t, axis=0)


class AmbientTurbulence:
    """The frozen field of one seed, sampled at the rotor cells (see module doc).

    ``rows`` (n_cells,) are the cells' lateral node indices into ``y_m``, ``delay_s`` (n_cells,)
    their convection delays x / U_c. Stateless in time: the plant's clock says where we are.
    """

    def __init__(self, y_m: np.ndarray, u_mean_mps: float, intensity: float, cfg: AmbientConfig,
                 seed: int, h_s: float, rows: np.ndarray, x_cells_m: np.ndarray,
                 field_mps: np.ndarray | None = None) -> None:
        """``field_mps``: this seed's field as :func:`synthesise` made it before (the spin-up
        cache keeps it: at 1024 turbines the synthesis takes minutes); None synthesises it."""
        self.sigma_mps = intensity * u_mean_mps
        self.h_s = h_s
        y_m = np.asarray(y_m, dtype=float)
        if field_mps is None:
            field_mps = synthesise(y_m, u_mean_mps, self.sigma_mps, cfg, h_s, seed)
        elif np.shape(field_mps) != (field_length(cfg, h_s), y_m.size) \
                or not np.all(np.isfinite(field_mps)):
            raise ValueError(f"ambient field of shape {np.shape(field_mps)} does not fit "
                             f"({field_length(cfg, h_s)}, {y_m.size}) or is not finite")
        self.field_mps = np.asarray(field_mps, dtype=float)
        self.period_s = self.field_mps.shape[0] * h_s
        self.rows = np.asarray(rows, dtype=np.int64)
        self.delay_s = np.asarray(x_cells_m, dtype=float) / u_mean_mps

    def at_cells(self, time_s: float) -> np.ndarray:
        """u' (m/s) at every rotor cell at plant time ``time_s``, shape (n_cells,)."""
        n_t = self.field_mps.shape[0]
        pos = ((time_s - self.delay_s) % self.period_s) / self.h_s
        k0 = np.floor(pos).astype(np.int64) % n_t
        frac = pos - np.floor(pos)
        k1 = (k0 + 1) % n_t
        return (1.0 - frac) * self.field_mps[k0, self.rows] + frac * self.field_mps[k1, self.rows]
