"""Per-turbine unscented Kalman filter (filterpy) for the rotor-disk speed and filtered C'_T.

State x = [U (m/s), ĉ (filtered C'_T)]. Process over one step h: U random walk,
ĉ(k+1) = a ĉ(k) + (1 − a) c_cmd(k) with a = exp(−h/τ) (DESIGN §4). Measurements, a configurable
subset: P = κ_P U³ ĉ, F = κ_F U² ĉ, the applied C'_T ĉ and U itself. Power and thrust are
handled in MW and MN inside the filter (SI outside) so the covariances stay well scaled.
Innovation gating: a sample whose normalised innovation squared exceeds the χ² quantile of the
chosen false-rejection probability is rejected (the filter only predicts) and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from scipy.stats import chi2

from wfdmpc.estimator.settings import EstimatorSettings
from wfdmpc.qp.instance import QPParameters

_UNIT = 1e6  # W -> MW and N -> MN inside the filter


@dataclass(frozen=True)
class Estimate:
    """One step's estimate. Variances are the filter's posterior ones; ``nis`` is the
    normalised innovation squared of the sample (NaN without measurements)."""

    U_mps: float
    ct_filtered: float
    U_var: float
    ct_var: float
    power_W: float
    thrust_N: float
    power_var_W2: float
    nis: float
    rejected: bool
    n_rejected: int


class TurbineEstimator:
    """Kalman estimator of one turbine (see module doc); ``step`` once per control step h."""

    def __init__(self, params: QPParameters, settings: EstimatorSettings | None = None,
                 U0: float = 8.0, ct0: float = 1.0) -> None:
        self.params = params
        self.settings = settings or EstimatorSettings()
        s = self.settings
        self.a = params.lag_a
        self.kP = params.kappa_P / _UNIT
        self.kF = params.kappa_F / _UNIT
        self.meas = s.measurements
        sd = {"power": s.power_noise_W / _UNIT, "thrust": s.thrust_noise_N / _UNIT,
              "ct_applied": s.ct_noise, "U_disk": s.U_noise_mps}
        self.R = np.diag([sd[m] ** 2 for m in self.meas])
        self.Q = np.diag([s.U_walk_mps**2, s.ct_process**2])
        self.gate = (None if s.gate_probability is None
                     else float(chi2.ppf(1.0 - s.gate_probability, df=len(self.meas))))
        points = MerweScaledSigmaPoints(2, alpha=s.sigma_alpha, beta=s.sigma_beta,
                                        kappa=s.sigma_kappa)
        self.ukf = UnscentedKalmanFilter(dim_x=2, dim_z=len(self.meas), dt=params.h_s,
                                         hx=self._hx, fx=self._fx, points=points)
        self.reset(U0, ct0)

    # -- model ------------------------------------------------------------------------------
    def _fx(self, x: np.ndarray, dt: float, ct_command: float = 0.0) -> np.ndarray:
        del dt  # one step of h; the lag pole already holds h
        return np.array([x[0], self.a * x[1] + (1.0 - self.a) * ct_command])

    def _hx(self, x: np.ndarray) -> np.ndarray:
        U, c = x
        values = {"power": self.kP * U**3 * c, "thrust": self.kF * U**2 * c,
                  "ct_applied": c, "U_disk": U}
        return np.array([values[m] for m in self.meas])

    # -- API --------------------------------------------------------------------------------
    def reset(self, U0: float, ct0: float, U_var: float | None = None,
              ct_var: float | None = None) -> None:
        """Restart from U0 (m/s, > 0) and ĉ0 with the settings' (or given) variances."""
        if not (np.isfinite(U0) and U0 > 0):
            raise ValueError(f"U0 = {U0!r} is out of range (allowed: > 0 m/s)")
        if not np.isfinite(ct0):
            raise ValueError(f"ct0 = {ct0!r} must be finite")
        s = self.settings
        self.ukf.x = np.array([float(U0), float(ct0)])
        self.ukf.P = np.diag([U_var or s.U_var0, ct_var or s.ct_var0])
        self.ukf.Q = self.Q
        self.ukf.R = self.R
        self.n_rejected = 0
        self.n_steps = 0

    def step(self, ct_command: float, power_W: float | None = None,
             thrust_N: float | None = None, ct_applied: float | None = None,
             U_disk_mps: float | None = None) -> Estimate:
        """Advance one step with the command applied over it, then update with the new samples.

        Every configured measurement must be given (finite); unconfigured ones must be None.
        """
        given = {"power": power_W, "thrust": thrust_N, "ct_applied": ct_applied,
                 "U_disk": U_disk_mps}
        for name, value in given.items():
            if name in self.meas and (value is None or not np.isfinite(value)):
                raise ValueError(f"measurement '{name}' is configured and must be a finite "
                                 f"number, got {value!r}")
            if name not in self.meas and value is not None:
                raise ValueError(f"measurement '{name}' is not configured (configured: "
                                 f"{self.meas})")
        if not np.isfinite(ct_command):
            raise ValueError(f"ct_command = {ct_command!r} must be finite")
        scale = {"power": _UNIT, "thrust": _UNIT, "ct_applied": 1.0, "U_disk": 1.0}
        z = np.array([float(given[m]) / scale[m] for m in self.meas])
        ukf = self.ukf
        ukf.predict(ct_command=float(ct_command))
        sigmas_h = np.array([self._hx(s) for s in ukf.sigmas_f])
        zp, S = unscented_transform(sigmas_h, ukf.Wm, ukf.Wc, self.R)
        innovation = z - zp
        nis = float(innovation @ np.linalg.solve(S, innovation))
        rejected = self.gate is not None and nis > self.gate
        if rejected:
            self.n_rejected += 1
            # keep filterpy's posterior consistent with the prior we keep
            ukf.x_post, ukf.P_post = ukf.x.copy(), ukf.P.copy()
        else:
            ukf.update(z)
        ukf.P = 0.5 * (ukf.P + ukf.P.T)  # symmetric by construction, kept so numerically
        self.n_steps += 1
        return self._estimate(nis, rejected)

    def _estimate(self, nis: float, rejected: bool) -> Estimate:
        U, c = (float(v) for v in self.ukf.x)
        P = self.ukf.P
        # power variance by linearisation: ∂P/∂U = 3 κ_P U² ĉ, ∂P/∂ĉ = κ_P U³
        grad = np.array([3.0 * self.kP * U**2 * c, self.kP * U**3]) * _UNIT
        return Estimate(U_mps=U, ct_filtered=c, U_var=float(P[0, 0]), ct_var=float(P[1, 1]),
                        power_W=self.kP * U**3 * c * _UNIT, thrust_N=self.kF * U**2 * c * _UNIT,
                        power_var_W2=float(grad @ P @ grad), nis=nis, rejected=bool(rejected),
                        n_rejected=self.n_rejected)

    @property
    def covariance(self) -> np.ndarray:
        """Posterior covariance of [U (m/s), ĉ], shape (2, 2)."""
        return self.ukf.P.copy()
