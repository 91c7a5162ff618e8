"""Per-turbine unscented Kalman filter (filterpy) for the rotor-disk speed and filtered C'_T.

State x = [U (m/s), ĉ (filtered C'_T)]. Process over one step h: U random walk,
ĉ(k+1) = a ĉ(k) + (1 − a) c_cmd(k) with a = exp(−h/τ) (docs/design.md §4). Measurements, a
configurable subset: P = κ_P U³ ĉ, F = κ_F U² ĉ, the applied C'_T ĉ and U itself. Power and thrust
are handled in MW and MN inside the filter (SI outside) so the covariances stay well scaled.
Innovation gating: a sample whose normalised innovation squared exceeds the χ² quantile of the
chosen false-rejection probability is rejected (the filter only predicts) and counted.

Not drifting (``EstimatorSettings.adaptive``, the default): the U random walk is adapted from the
innovations by covariance matching (Mohamed & Schwarz, J. Geodesy 73, 1999, eq. 26: Q̂ = K C_ν Kᵀ
with C_ν the recent innovation covariance), so a turbine in turbulence or under a wake that
moves gets the process noise it needs; after ``gate_recovery_steps`` rejections in a row the
filter resets its U variance and takes the sample, so a prior that has drifted away cannot
lock itself out; and the power model carries the rated cap, so a capped reading does not pull U.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from scipy.stats import chi2

from wfdmpc.estimator.settings import EstimatorSettings
from wfdmpc.qp.instance import QPParameters

_UNIT = 1e6  # W -> MW and N -> MN inside the filter
SHAPE_VAR0 = 1e-4  # initial variance of ρ (its spread across wakes is a few per cent)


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
        self.P_cap = None if s.rated_power_W is None else s.rated_power_W / _UNIT
        self.meas = s.measurements
        sd = {"power": s.power_noise_W / _UNIT, "thrust": s.thrust_noise_N / _UNIT,
              "ct_applied": s.ct_noise, "U_disk": s.U_noise_mps}
        self.R = np.diag([sd[m] ** 2 for m in self.meas])
        rel = {"power": s.power_noise_rel, "thrust": s.thrust_noise_rel}
        self.R_rel = np.array([rel.get(m, 0.0) for m in self.meas])  # share of the reading
        self.shape = s.shape_walk > 0  # third state ρ (see EstimatorSettings.shape_walk)
        self.dim_x = 3 if self.shape else 2
        self.Q = np.diag([s.U_walk_mps**2, s.ct_process**2] + ([s.shape_walk**2] if self.shape
                                                               else []))
        self.gate = (None if s.gate_probability is None
                     else float(chi2.ppf(1.0 - s.gate_probability, df=len(self.meas))))
        points = MerweScaledSigmaPoints(self.dim_x, alpha=s.sigma_alpha, beta=s.sigma_beta,
                                        kappa=s.sigma_kappa)
        self.ukf = UnscentedKalmanFilter(dim_x=self.dim_x, dim_z=len(self.meas), dt=params.h_s,
                                         hx=self._hx, fx=self._fx, points=points)
        self.reset(U0, ct0)

    # -- model ------------------------------------------------------------------------------
    def _fx(self, x: np.ndarray, dt: float, ct_command: float = 0.0) -> np.ndarray:
        del dt  # one step of h; the lag pole already holds h
        out = x.copy()
        out[1] = self.a * x[1] + (1.0 - self.a) * ct_command
        return out

    def _hx(self, x: np.ndarray) -> np.ndarray:
        U, c = x[0], x[1]
        rho = x[2] if self.shape else 1.0
        power = self.kP * U**3 * c
        if self.P_cap is not None:
            power = min(power, self.P_cap)
        values = {"power": power, "thrust": self.kF * (rho * U) ** 2 * c,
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
        self.ukf.x = np.array([float(U0), float(ct0)] + ([1.0] if self.shape else []))
        self.ukf.P = np.diag([U_var or s.U_var0, ct_var or s.ct_var0]
                             + ([SHAPE_VAR0] if self.shape else []))
        self.ukf.Q = self.Q.copy()
        self.ukf.R = self.R
        self.C_nu: np.ndarray | None = None  # recent innovation covariance (adaptive Q)
        self.n_rejected = 0
        self.n_consecutive = 0
        self.n_steps = 0

    def state(self) -> dict[str, np.ndarray]:
        """The filter's full state (copies) for a snapshot; see :meth:`set_state`."""
        nz = len(self.meas)
        C = np.full((nz, nz), np.nan) if self.C_nu is None else self.C_nu.copy()
        return {"x": self.ukf.x.copy(), "P": self.ukf.P.copy(), "Q": np.array(self.ukf.Q),
                "C_nu": C, "consecutive": np.array(self.n_consecutive)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Continue from :meth:`state` of a filter with the same settings; the rejection and
        step counters start again from 0 (they count the window that follows)."""
        nz = len(self.meas)
        d = self.dim_x
        shapes = {"x": (d,), "P": (d, d), "Q": (d, d), "C_nu": (nz, nz)}
        for key, shape in shapes.items():
            if np.shape(state[key]) != shape:
                raise ValueError(f"estimator state {key!r} has shape {np.shape(state[key])}, "
                                 f"expected {shape} (a filter with other settings?)")
        self.ukf.x = np.array(state["x"], dtype=float)
        self.ukf.P = np.array(state["P"], dtype=float)
        self.ukf.Q = np.array(state["Q"], dtype=float)
        C = np.array(state["C_nu"], dtype=float)
        self.C_nu = None if np.isnan(C).any() else C
        self.n_consecutive = int(state["consecutive"])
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
        measured = {m: float(v) for m, v in given.items() if v is not None}  # all configured
        z = np.array([measured[m] / scale[m] for m in self.meas])
        ukf, s = self.ukf, self.settings
        ukf.predict(ct_command=float(ct_command))
        sigmas_h = np.array([self._hx(s) for s in ukf.sigmas_f])
        R = self._R(np.dot(ukf.Wm, sigmas_h))
        zp, S = unscented_transform(sigmas_h, ukf.Wm, ukf.Wc, R)
        innovation = z - zp
        nis = float(innovation @ np.linalg.solve(S, innovation))
        rejected = self.gate is not None and nis > self.gate
        if rejected:
            self.n_rejected += 1
            self.n_consecutive += 1
        else:
            self.n_consecutive = 0
        recover = (rejected and s.gate_recovery_steps is not None
                   and self.n_consecutive >= s.gate_recovery_steps)
        if recover:  # the prior is what is wrong: widen it and take the sample
            ukf.P[0, 0] = max(ukf.P[0, 0], s.U_var0)
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
            self.n_consecutive = 0
        if rejected and not recover:
            # keep filterpy's posterior consistent with the prior we keep
            ukf.x_post, ukf.P_post = ukf.x.copy(), ukf.P.copy()
        else:
            ukf.update(z, R=R)
            if s.adaptive:
                self._adapt(innovation, S)
        ukf.P = 0.5 * (ukf.P + ukf.P.T)  # symmetric by construction, kept so numerically
        self.n_steps += 1
        return self._estimate(nis, rejected)

    def _R(self, z_pred: np.ndarray) -> np.ndarray:
        """Measurement covariance at predicted readings ``z_pred`` (filter units)."""
        if not np.any(self.R_rel):
            return self.R
        return self.R + np.diag((self.R_rel * z_pred) ** 2)

    def _adapt(self, innovation: np.ndarray, S: np.ndarray) -> None:
        """Covariance matching of the U random walk: Q_U = [K C_ν Kᵀ]_UU, clipped (see module
        doc); ĉ's process noise stays as configured (its model is exact up to ct_process)."""
        s = self.settings
        lam = s.adapt_forgetting
        outer = np.outer(innovation, innovation)
        self.C_nu = S.copy() if self.C_nu is None else (1 - lam) * self.C_nu + lam * outer
        K = self.ukf.K
        q_U = float(K[0] @ self.C_nu @ K[0])
        q_U = min(max(q_U, s.U_walk_mps**2), s.U_walk_max_mps**2)
        self.ukf.Q = np.diag([q_U, s.ct_process**2] + ([s.shape_walk**2] if self.shape else []))

    @property
    def U_walk_mps(self) -> float:
        """The random-walk standard deviation of U per step now (m/s; adapted or fixed)."""
        return float(np.sqrt(self.ukf.Q[0, 0]))

    def _estimate(self, nis: float, rejected: bool) -> Estimate:
        U, c = float(self.ukf.x[0]), float(self.ukf.x[1])
        rho = float(self.ukf.x[2]) if self.shape else 1.0
        P = self.ukf.P[:2, :2]
        # power variance by linearisation: ∂P/∂U = 3 κ_P U² ĉ, ∂P/∂ĉ = κ_P U³
        grad = np.array([3.0 * self.kP * U**2 * c, self.kP * U**3]) * _UNIT
        return Estimate(U_mps=U, ct_filtered=c, U_var=float(P[0, 0]), ct_var=float(P[1, 1]),
                        power_W=self.kP * U**3 * c * _UNIT,
                        thrust_N=self.kF * (rho * U) ** 2 * c * _UNIT,
                        power_var_W2=float(grad @ P @ grad), nis=nis, rejected=bool(rejected),
                        n_rejected=self.n_rejected)

    @property
    def covariance(self) -> np.ndarray:
        """Posterior covariance of [U (m/s), ĉ(, ρ)], shape (2, 2) or (3, 3)."""
        return self.ukf.P.copy()
