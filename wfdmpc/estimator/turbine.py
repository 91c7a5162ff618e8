"""Per-turbine unscented Kalman filter (filterpy) for the rotor-disk speed and filtered C'_T.

Physical model over one step h: U random walk, ĉ(k+1) = a ĉ(k) + (1 − a) c_cmd(k) with
a = exp(−h/τ) (docs/design.md §4), and optionally ρ, thrust's square-mean over power's cube-mean
rotor speed, a random walk. Measurements, a configurable subset: P = min(κ_P U³ ĉ, P_rated),
F = κ_F (ρU)² ĉ, the applied C'_T ĉ and U itself.

The filter's state is x = [ln U, ln ĉ(, ln ρ)] and power and thrust enter as g(y) = ln(y + y₀),
y₀ their absolute noise level (MW, MN inside the filter). Why: P and F are then linear in the
state, ``ln P = ln κ_P + 3 ln U + ln ĉ``, and the sensors' relative noise becomes additive noise of
constant size, so one update is the exact Gaussian one at any wind speed. In linear U (the first
releases) the filter diverged deep in the 256-turbine farm's wake (U_disk 1.3–4 m/s): a prior of
1 m/s — the initial variance, a gate recovery, or an adapted walk — is as wide as U there; the
sigma points' mean of κ U³ then lies far above κ Ū³, the update overshot (U 3.2 → 2.6 on the
first sample), and sigma points at U ≤ 0, where F = κ_F U² ĉ has its mirror branch, sent U to
−17 m/s. The log state also keeps U, ĉ and ρ positive by construction. Variances and the random
walks stay specified in physical units (m/s, C'_T) and are carried over to the log state by the
delta method (σ_lnU = σ_U / U), capped at LN_VAR_MAX.

Innovation gating: a sample whose normalised innovation squared exceeds the χ² quantile of the
chosen false-rejection probability is rejected (the filter only predicts) and counted; the first
sample after a reset is not gated (there is no prediction yet to contradict).

``state()``/``set_state()`` snapshots hold the log state and its covariance (keys ``x_ln``,
``P_ln``, ``q_U_ln``, ``C_nu_ln``); a snapshot of the linear-U filter (keys ``x``, ``P``) is
refused with a clear error rather than misread.

Not drifting (``EstimatorSettings.adaptive``, the default): the U random walk is adapted from the
innovations by covariance matching (Mohamed & Schwarz, J. Geodesy 73, 1999, eq. 26: Q̂ = K C_ν Kᵀ
with C_ν the recent innovation covariance), so a turbine in turbulence or under a wake that
moves gets the process noise it needs; after ``gate_recovery_steps`` rejections in a row the
filter resets its U variance and takes the sample, so a prior that has drifted away cannot
lock itself out; and the power model carries the rated cap, so a capped reading does not pull U.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from scipy.stats import chi2

from wfdmpc.estimator.settings import EstimatorSettings
from wfdmpc.qp.instance import QPParameters

_UNIT = 1e6  # W -> MW and N -> MN inside the filter
SHAPE_VAR0 = 1e-4  # initial variance of ln ρ (its spread across wakes is a few per cent)
# Largest variance of a log state from a physical one (σ = 1: a factor e): a wider prior says
# nothing more and would put sigma points where no turbine operates (e.g. 1 (m/s)² at 0.5 m/s).
LN_VAR_MAX = 1.0
# ĉ's floor in the log state: C'_T below it is a feathered rotor (the readings carry no U then).
CT_FLOOR = 1e-3
_LOG_MEASUREMENTS = ("power", "thrust")  # measured through g(y) = ln(y + y₀)


def _upper_cholesky(A: np.ndarray) -> np.ndarray:
    """The upper Cholesky factor U (UᵀU = A) filterpy's sigma points take, from numpy's LAPACK
    call: the factor filterpy's default (scipy.linalg.cholesky) gives, without scipy's wrapper
    (≈ 5 µs of 11 per call at n = 3; a filter step takes two)."""
    return np.linalg.cholesky(A).T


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
        self.sd_abs = np.array([sd[m] for m in self.meas])  # absolute noise, filter units
        rel = {"power": s.power_noise_rel, "thrust": s.thrust_noise_rel}
        self.R_rel = np.array([rel.get(m, 0.0) for m in self.meas])  # share of the reading
        self.is_log = np.array([m in _LOG_MEASUREMENTS for m in self.meas])
        self.y0 = np.where(self.is_log, self.sd_abs, 0.0)  # offset of g(y) = ln(y + y₀)
        self.shape = s.shape_walk > 0  # third state ρ (see EstimatorSettings.shape_walk)
        self.dim_x = 3 if self.shape else 2
        self.gate = (None if s.gate_probability is None
                     else float(chi2.ppf(1.0 - s.gate_probability, df=len(self.meas))))
        points = MerweScaledSigmaPoints(self.dim_x, alpha=s.sigma_alpha, beta=s.sigma_beta,
                                        kappa=s.sigma_kappa, sqrt_method=_upper_cholesky)
        self.ukf = UnscentedKalmanFilter(dim_x=self.dim_x, dim_z=len(self.meas), dt=params.h_s,
                                         hx=self._hx, fx=self._fx, points=points)
        # filterpy sums the cross covariance point by point (2n + 1 outer products); with its
        # default residuals (plain differences, as here) it is this one product
        self.ukf.cross_variance = self._cross_variance
        self.reset(U0, ct0)

    # -- model (log state) ------------------------------------------------------------------
    def _fx(self, x: np.ndarray, dt: float, ct_command: float = 0.0) -> np.ndarray:
        del dt  # one step of h; the lag pole already holds h
        out = x.copy()
        c = self.a * math.exp(x[1]) + (1.0 - self.a) * ct_command
        out[1] = math.log(max(c, CT_FLOOR))
        return out

    def _physical(self, X: np.ndarray) -> np.ndarray:
        """Readings [P (MW), F (MN), ĉ, U (m/s)] of the configured set at log states ``X``
        (rows, (n, dim_x)) → (n, len(meas))."""
        U, c = np.exp(X[:, 0]), np.exp(X[:, 1])
        rho = np.exp(X[:, 2]) if self.shape else 1.0
        cols = []
        for m in self.meas:
            if m == "power":
                power = self.kP * U**3 * c
                cols.append(power if self.P_cap is None else np.minimum(power, self.P_cap))
            elif m == "thrust":
                cols.append(self.kF * (rho * U) ** 2 * c)
            else:
                cols.append(c if m == "ct_applied" else U)
        return np.stack(cols, axis=1)

    def _hx_points(self, X: np.ndarray) -> np.ndarray:
        """The filter's measurement function at the rows of ``X`` (all sigma points at once)."""
        Y = self._physical(X)
        return np.where(self.is_log, np.log(np.maximum(Y, 0.0) + self.y0), Y)

    def _cross_variance(self, x: np.ndarray, z: np.ndarray, sigmas_f: np.ndarray,
                        sigmas_h: np.ndarray) -> np.ndarray:
        """Σ_i Wc_i (χ_i − x)(γ_i − z)ᵀ, (dim_x, dim_z): filterpy's cross covariance at once."""
        return (self.ukf.Wc[:, None] * (sigmas_f - x)).T @ (sigmas_h - z)

    def _hx(self, x: np.ndarray) -> np.ndarray:
        return self._hx_points(np.asarray(x, dtype=float)[None, :])[0]

    def _q_ln(self, x: np.ndarray, q_U_ln: float | None = None) -> np.ndarray:
        """Process noise of the log state at ``x``: the physical walks over the values (delta
        method); ``q_U_ln`` replaces U's (the adapted one)."""
        s = self.settings
        U, c = math.exp(x[0]), math.exp(x[1])
        q_U = (s.U_walk_mps / U) ** 2 if q_U_ln is None else q_U_ln
        q = [min(q_U, LN_VAR_MAX), min((s.ct_process / c) ** 2, LN_VAR_MAX)]
        if self.shape:
            # At the rated cap power says nothing of U and thrust only sees ρU: a walking ρ would
            # let U walk with it, so ρ is held at what the uncapped samples taught it.
            capped = self.P_cap is not None and self.kP * U**3 * c >= self.P_cap
            q.append(0.0 if capped else s.shape_walk**2)
        return np.diag(q)

    # -- API --------------------------------------------------------------------------------
    def reset(self, U0: float, ct0: float, U_var: float | None = None,
              ct_var: float | None = None) -> None:
        """Restart from U0 (m/s, > 0) and ĉ0 (≥ 0, floored at CT_FLOOR) with the settings' (or
        given) variances (physical units: (m/s)² and C'_T²)."""
        if not (np.isfinite(U0) and U0 > 0):
            raise ValueError(f"U0 = {U0!r} is out of range (allowed: > 0 m/s)")
        if not (np.isfinite(ct0) and ct0 >= 0):
            raise ValueError(f"ct0 = {ct0!r} is out of range (allowed: finite, ≥ 0)")
        s = self.settings
        c0 = max(float(ct0), CT_FLOOR)
        self.ukf.x = np.array([math.log(U0), math.log(c0)] + ([0.0] if self.shape else []))
        var = [min((U_var or s.U_var0) / U0**2, LN_VAR_MAX),
               min((ct_var or s.ct_var0) / c0**2, LN_VAR_MAX)]
        self.ukf.P = np.diag(var + ([SHAPE_VAR0] if self.shape else []))
        self.q_U_ln: float | None = None  # adapted walk of ln U (None: the configured one)
        self.C_nu: np.ndarray | None = None  # recent innovation covariance (adaptive Q)
        self.n_rejected = 0
        self.n_consecutive = 0
        self.n_steps = 0
        self.fresh = True  # no sample since the (re)start

    def state(self) -> dict[str, np.ndarray]:
        """The filter's full state (copies, log state and log-space covariances) for a
        snapshot; see :meth:`set_state`."""
        nz = len(self.meas)
        C = np.full((nz, nz), np.nan) if self.C_nu is None else self.C_nu.copy()
        q = np.nan if self.q_U_ln is None else self.q_U_ln
        return {"x_ln": self.ukf.x.copy(), "P_ln": self.ukf.P.copy(), "q_U_ln": np.array(q),
                "C_nu_ln": C, "consecutive": np.array(self.n_consecutive)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Continue from :meth:`state` of a filter with the same settings; the rejection and
        step counters start again from 0 (they count the window that follows)."""
        nz = len(self.meas)
        d = self.dim_x
        shapes = {"x_ln": (d,), "P_ln": (d, d), "q_U_ln": (), "C_nu_ln": (nz, nz),
                  "consecutive": ()}
        missing = sorted(set(shapes) - set(state))
        if missing:
            raise ValueError(f"estimator state lacks {missing} (has {sorted(state)}): a snapshot "
                             "of another filter version (the linear-U filter before the log "
                             "state, e.g. from an old warm-up cache?): rebuild it")
        for key, shape in shapes.items():
            if np.shape(state[key]) != shape:
                raise ValueError(f"estimator state {key!r} has shape {np.shape(state[key])}, "
                                 f"expected {shape} (a filter with other settings?)")
        self.ukf.x = np.array(state["x_ln"], dtype=float)
        self.ukf.P = np.array(state["P_ln"], dtype=float)
        q = float(state["q_U_ln"])
        self.q_U_ln = None if math.isnan(q) else q
        C = np.array(state["C_nu_ln"], dtype=float)
        self.C_nu = None if np.isnan(C).any() else C
        self.n_consecutive = int(state["consecutive"])
        self.n_rejected = 0
        self.n_steps = 0
        self.fresh = False  # the restored prior is a prediction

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
        y = np.array([measured[m] / scale[m] for m in self.meas])
        z = np.where(self.is_log, np.log(np.maximum(y, 0.0) + self.y0), y)
        ukf, s = self.ukf, self.settings
        ukf.Q = self._q_ln(ukf.x, self.q_U_ln)
        ukf.predict(ct_command=float(ct_command))
        sigmas_h = self._hx_points(ukf.sigmas_f)
        R = self._R(np.dot(ukf.Wm, sigmas_h))
        zp, S = unscented_transform(sigmas_h, ukf.Wm, ukf.Wc, R)
        predicted = (zp, S)  # the update's unscented transform (of the points it maps)
        innovation = z - zp
        nis = float(innovation @ np.linalg.solve(S, innovation))
        # The first sample after a reset is not gated: the prior then is only the start guess
        # (a noisy U_disk, ρ = 1), not a prediction a sample could contradict.
        rejected = self.gate is not None and not self.fresh and nis > self.gate
        self.fresh = False
        if rejected:
            self.n_rejected += 1
            self.n_consecutive += 1
        else:
            self.n_consecutive = 0
        recover = (rejected and s.gate_recovery_steps is not None
                   and self.n_consecutive >= s.gate_recovery_steps)
        if recover:  # the prior is what is wrong: widen it and take the sample
            U = math.exp(ukf.x[0])
            ukf.P[0, 0] = max(ukf.P[0, 0], min(s.U_var0 / U**2, LN_VAR_MAX))
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
            sigmas_h = self._hx_points(ukf.sigmas_f)  # the update maps the widened points
            predicted = unscented_transform(sigmas_h, ukf.Wm, ukf.Wc, R)
            self.n_consecutive = 0
        if rejected and not recover:
            # keep filterpy's posterior consistent with the prior we keep
            ukf.x_post, ukf.P_post = ukf.x.copy(), ukf.P.copy()
        else:
            # filterpy maps each sigma point through hx in order: hand it the rows computed
            # above at once (the same numbers; one vectorised call instead of 2n + 1), and the
            # unscented transform of them made above (its own would be the same numbers again)
            rows = iter(sigmas_h)
            ukf.update(z, R=R, hx=lambda _x: next(rows), UT=lambda *_: predicted)
            if s.adaptive:
                self._adapt(innovation, S)
        ukf.P = 0.5 * (ukf.P + ukf.P.T)  # symmetric by construction, kept so numerically
        self.n_steps += 1
        return self._estimate(nis, rejected)

    def _R(self, z_pred: np.ndarray) -> np.ndarray:
        """Measurement covariance at predicted measurements ``z_pred`` (filter units; power and
        thrust through g, whose noise is the physical one over g′ = 1/(y + y₀))."""
        y = np.where(self.is_log, np.maximum(np.exp(z_pred) - self.y0, 0.0), z_pred)
        var = self.sd_abs**2 + (self.R_rel * y) ** 2
        return np.diag(np.where(self.is_log, var / (y + self.y0) ** 2, var))

    def _adapt(self, innovation: np.ndarray, S: np.ndarray) -> None:
        """Covariance matching of the U random walk: Q_U = [K C_ν Kᵀ]_UU, clipped (see module
        doc); ĉ's process noise stays as configured (its model is exact up to ct_process).
        In the log state Q_U is ln U's, so the clip [U_walk, U_walk_max] (m/s) is over Û."""
        s = self.settings
        lam = s.adapt_forgetting
        outer = np.outer(innovation, innovation)
        self.C_nu = S.copy() if self.C_nu is None else (1 - lam) * self.C_nu + lam * outer
        K = self.ukf.K
        U = math.exp(self.ukf.x[0])
        q_U = float(K[0] @ self.C_nu @ K[0])
        self.q_U_ln = min(max(q_U, (s.U_walk_mps / U) ** 2), (s.U_walk_max_mps / U) ** 2)

    @property
    def U_walk_mps(self) -> float:
        """The random-walk standard deviation of U per step now (m/s; adapted or fixed)."""
        return float(np.sqrt(self._q_ln(self.ukf.x, self.q_U_ln)[0, 0]) * math.exp(self.ukf.x[0]))

    def _estimate(self, nis: float, rejected: bool) -> Estimate:
        x = self.ukf.x
        U, c = math.exp(x[0]), math.exp(x[1])
        rho = math.exp(x[2]) if self.shape else 1.0
        P = self.covariance[:2, :2]
        # power variance by linearisation: ∂P/∂U = 3 κ_P U² ĉ, ∂P/∂ĉ = κ_P U³
        grad = np.array([3.0 * self.kP * U**2 * c, self.kP * U**3]) * _UNIT
        return Estimate(U_mps=U, ct_filtered=c, U_var=float(P[0, 0]), ct_var=float(P[1, 1]),
                        power_W=self.kP * U**3 * c * _UNIT,
                        thrust_N=self.kF * (rho * U) ** 2 * c * _UNIT,
                        power_var_W2=float(grad @ P @ grad), nis=nis, rejected=bool(rejected),
                        n_rejected=self.n_rejected)

    @property
    def covariance(self) -> np.ndarray:
        """Posterior covariance of [U (m/s), ĉ(, ρ)], shape (2, 2) or (3, 3): the log state's
        carried over by the delta method, diag(x) P_ln diag(x)."""
        d = np.exp(self.ukf.x)
        return self.ukf.P * np.outer(d, d)
