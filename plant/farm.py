"""The wind farm plant: the 2-D wake flow, actuator-disk turbines, turbine-level control.

Step contract (input → output): ``step_ct(c)`` or ``step_power(P*)`` advance the flow by h and
return a :class:`PlantMeasurement`. Within a step, in this order:

1. the applied C'_T follows the command through the lag ``ĉ ← a ĉ + (1-a) c``, ``a = exp(-h/τ)``
   (docs/design.md §4's filter; ``lag=False`` or τ = 0 applies c directly);
2. rotor speeds are sampled from the flow at the start of the step and the rotor forces built from
   them and ĉ (explicit actuator, as WFSim); power and thrust of the step are computed from the
   same speeds and ĉ, so the measurement of step k is the power extracted during step k
   (WFSim reports its power at t_{k} from the same start-of-step field);
3. the inflow advances to the new time and the flow is advanced by :class:`plant.flow.FlowSolver`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from plant.actuator import Rotors, RotorSample, ct_from_power, lag_coefficient, rated_cap_W
from plant.ambient import AmbientTurbulence
from plant.flow import FlowSolver, StepStats
from plant.grid import Grid
from plant.inflow import InflowTurbulence, MeasuredInflow
from plant.mixing import mixing_length_m
from plant.rotor import RotorTurbines, greedy_ct_prime

if TYPE_CHECKING:
    from wfdmpc.config import PlantConfig


@dataclass(frozen=True)
class PlantMeasurement:
    """What the plant reports after a step (SI). Arrays have shape (N,), turbine order WT1..WTN.

    ``power_W`` (W, rated cap applied) and ``thrust_N`` (N) are those of the step just taken,
    with ``ct_applied`` (the lagged C'_T used in it) and the rotor speeds at its start;
    ``ct_command`` is the command in force during the step. ``U_disk_mps`` is the cube-mean rotor
    speed ``(mean_j U_j³)^(1/3)`` over the rotor cells (m/s), so ``P = κ_P C'_T U_disk³``
    exactly before the cap; ``u_inflow_mps`` is the lateral mean of the inflow u at ``time_s``.
    """

    time_s: float
    power_W: np.ndarray
    thrust_N: np.ndarray
    ct_applied: np.ndarray
    ct_command: np.ndarray
    U_disk_mps: np.ndarray
    u_inflow_mps: float


class WindFarm:
    """A farm of actuator-disk turbines in a WFSim-class dynamic wake model, from a uniform start.

    ``lag``: apply the first-order C'_T lag (closed loop); ``False`` applies commands directly
    (open-loop comparison with WFSim). ``ambient_field_mps``: the ambient field of this config
    made before (:class:`~plant.ambient.AmbientTurbulence`; the spin-up cache keeps it).
    """

    def __init__(self, config: PlantConfig, *, lag: bool = True,
                 ambient_field_mps: np.ndarray | None = None) -> None:
        self.config = config
        self.grid = Grid.from_mesh(config.mesh)
        site, turb, tc = config.site, config.turbines, config.time
        self.n_turbines = turb.count
        self.h_s = tc.h
        self.rotors = Rotors(self.grid, turb, site.rho_air_kgm3)
        self.kappa_P = self.rotors.kappa_P
        self.kappa_F = self.rotors.kappa_F
        self.lag_a = lag_coefficient(tc.h, turb.tau_s) if lag else 0.0
        wind_dir = math.atan2(site.v_inf, site.u_inf)
        lm = mixing_length_m(self.grid, np.asarray(turb.x), np.asarray(turb.y), turb.diameter,
                             site.d_lower, site.d_upper, site.lm_slope, wind_dir)
        self.flow = FlowSolver(self.grid, rho_air_kgm3=site.rho_air_kgm3,
                               dt_star_s=tc.momentum_dt_factor * tc.h,
                               lm_m=lm, u_init_mps=site.u_inf, v_init_mps=site.v_inf,
                               outer_iterations=config.numerics.outer_iterations,
                               stencil=config.numerics.stress_stencil)
        self.inflow = None
        self.ambient = None
        if site.turbulence_intensity > 0 and site.turbulence_model == "ambient":
            self.ambient = AmbientTurbulence(
                self.grid.y_m, site.u_inf, site.turbulence_intensity, config.ambient,
                site.turbulence_seed, tc.h, self.rotors.row, self.grid.x_m[self.rotors.col],
                ambient_field_mps)
        elif site.turbulence_intensity > 0:
            self.inflow = InflowTurbulence(self.grid.y_m, site.u_inf, site.turbulence_intensity,
                                           site.turbulence_time_s, site.turbulence_length_m,
                                           site.turbulence_seed, tc.h)
        self.measured_inflow = None if site.inflow_source == "constant" else \
            MeasuredInflow.from_csv(site.inflow_source, tc.spinup_s)
        self.rotor = None  # the paper's turbine (plant.rotor) instead of the C'_T lag
        if turb.model == "rotor":
            self.rotor = RotorTurbines(turb.rotor, self.n_turbines, self.kappa_P,
                                       turb.diameter / 2, turb.rated_power_W, tc.h, turb.ct_min,
                                       self.lag_a)
        self._rotor_power_W: np.ndarray | None = None  # the rotor's power over the last step
        self.time_s = 0.0
        self.unknowns = self.grid.unknowns
        self.ct_applied = np.full(self.n_turbines, turb.ct_initial)
        self.ct_command = self.ct_applied.copy()
        self.last_stats: StepStats | None = None

    # --- flow fields for figures (copies; full arrays incl. boundary/ghost entries) ----------
    @property
    def u_mps(self) -> np.ndarray:
        """u (m/s), shape (Nx, Ny), at (x_u[i], y_u[j])."""
        return self.flow.u.copy()

    @property
    def v_mps(self) -> np.ndarray:
        """v (m/s), shape (Nx, Ny), at (x_v[i], y_v[j])."""
        return self.flow.v.copy()

    @property
    def p(self) -> np.ndarray:
        """Pressure (Pa), shape (Nx, Ny), at the primary nodes (x_p[i], y_p[j])."""
        return self.flow.p.copy()

    @property
    def x_u(self) -> np.ndarray:
        return self.grid.x_u

    @property
    def y_u(self) -> np.ndarray:
        return self.grid.y_u

    @property
    def x_v(self) -> np.ndarray:
        return self.grid.x_v

    @property
    def y_v(self) -> np.ndarray:
        return self.grid.y_v

    @property
    def x_p(self) -> np.ndarray:
        return self.grid.x_m.copy()

    @property
    def y_p(self) -> np.ndarray:
        return self.grid.y_m.copy()

    # --- stepping ----------------------------------------------------------------------------
    def _vector(self, value: np.ndarray | float, name: str, unit: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(self.n_turbines, float(arr))
        if arr.shape != (self.n_turbines,):
            raise ValueError(f"{name}: expected {self.n_turbines} values (one per turbine), "
                             f"got shape {arr.shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name}: values must be finite and ≥ 0 {unit}, got {arr.tolist()}")
        return arr

    def _sample(self) -> RotorSample:
        du = None if self.ambient is None else self.ambient.at_cells(self.time_s)
        return self.rotors.sample(self.flow.u, self.flow.v, du)

    def _u_inflow_mps(self) -> float:
        return float(np.mean(self.flow.u[1, 1:-1]))

    def _measurement(self, sample: RotorSample,
                     power_W: np.ndarray | None = None) -> PlantMeasurement:
        power = self.rotors.power_W(sample, self.ct_applied) if power_W is None else power_W
        return PlantMeasurement(
            time_s=self.time_s,
            power_W=rated_cap_W(power, self.config.turbines.rated_power_W),
            thrust_N=self.rotors.thrust_N(sample, self.ct_applied),
            ct_applied=self.ct_applied.copy(), ct_command=self.ct_command.copy(),
            U_disk_mps=sample.U_disk_mps, u_inflow_mps=self._u_inflow_mps())

    def step_ct(self, ct_command: np.ndarray | float) -> PlantMeasurement:
        """One step of h with C'_T command(s) ``ct_command`` (dimensionless, ≥ 0); a rotor
        turbine is given the power of that command, ``κ_P c U_disk³``, as its setpoint."""
        c = self._vector(ct_command, "ct_command", "")
        if self.rotor is not None:
            return self._step_rotor(self.kappa_P * c * self._sample().mean_U3)
        self.ct_command = c.copy()
        self.ct_applied = self.lag_a * self.ct_applied + (1.0 - self.lag_a) * c
        sample = self._sample()
        return self._advance(sample)

    def _step_rotor(self, power_setpoint_W: np.ndarray) -> PlantMeasurement:
        """A rotor turbine's step; its ``ct_command`` is the C'_T its limited setpoint stands
        for (:meth:`RotorTurbines.ct_command`), the input of its response lag, in its range."""
        assert self.rotor is not None
        sample = self._sample()
        self.ct_command = self.rotor.ct_command(power_setpoint_W, sample.U_disk_mps)
        power, self.ct_applied = self.rotor.step(power_setpoint_W, sample.U_disk_mps)
        return self._advance(sample, power)

    def _advance(self, sample: RotorSample,
                 power_W: np.ndarray | None = None) -> PlantMeasurement:
        """Rotor forces from ``sample`` and the applied C'_T, then the flow over h."""
        force = self.rotors.force_field(sample, self.ct_applied)
        if self.inflow is not None:
            self.inflow.advance()
            u_in = self.inflow.u_mps()
        else:
            u_in = np.full(self.grid.Ny, self.config.site.u_inf)
        if self.measured_inflow is not None:  # the measured mean replaces u_inf (σ scales too)
            u_in = u_in * (self.measured_inflow.u_mps(self.time_s + self.h_s)
                           / self.config.site.u_inf)
        # WFSim under-relaxes the very first step from its uniform start (numerics option)
        relax = self.config.numerics.first_step_relaxation if self.time_s == 0.0 else 1.0
        self.last_stats = self.flow.step(force, u_in, self.config.site.v_inf, relax)
        self.time_s += self.h_s
        self._rotor_power_W = power_W
        # the step's power: start-of-step speeds, applied ĉ (or the rotor's own power)
        return self._measurement(sample, power_W)

    def ct_command_from_power(self, power_setpoint_W: np.ndarray | float) -> np.ndarray:
        """Turbine-level conversion of P* (W) into a C'_T command, with each rotor's own U_disk."""
        P = self._vector(power_setpoint_W, "power_setpoint_W", "W")
        t = self.config.turbines
        return ct_from_power(P, self._sample().U_disk_mps, self.kappa_P, t.ct_min, t.ct_max,
                             t.rated_power_W)

    def step_power(self, power_setpoint_W: np.ndarray | float) -> PlantMeasurement:
        """One step with power setpoints P* (W) through the turbine-level controller."""
        if self.rotor is not None:
            return self._step_rotor(self._vector(power_setpoint_W, "power_setpoint_W", "W"))
        return self.step_ct(self.ct_command_from_power(power_setpoint_W))

    def measure(self) -> PlantMeasurement:
        """The current state as a measurement (power at the applied C'_T, or the rotor's power
        over the last step), no step."""
        return self._measurement(self._sample(), self._rotor_power_W)

    def available_power_W(self) -> np.ndarray:
        """Greedy power now: ``κ_P U_disk³ ct_max`` (a rotor turbine: its greedy C'_T instead
        of ct_max and its generator efficiency η, as its power is electrical), rated-capped (W),
        shape (N,)."""
        t = self.config.turbines
        ct = t.ct_max if self.rotor is None else \
            min(t.ct_max, greedy_ct_prime()) * t.rotor.generator_efficiency
        P = self.kappa_P * self._sample().mean_U3 * ct
        return rated_cap_W(P, t.rated_power_W)

    # --- state -------------------------------------------------------------------------------
    def snapshot(self) -> dict[str, np.ndarray]:
        """Everything needed to continue exactly from here (arrays, copies)."""
        snap = {"u": self.flow.u.copy(), "v": self.flow.v.copy(), "p": self.flow.p.copy(),
                "time_s": np.array(self.time_s), "ct_applied": self.ct_applied.copy(),
                "ct_command": self.ct_command.copy()}
        if self.inflow is not None:
            snap.update(self.inflow.state())
        if self.rotor is not None:
            snap.update(self.rotor.state())
            snap["rotor_power"] = (np.zeros(self.n_turbines) if self._rotor_power_W is None
                                   else self._rotor_power_W.copy())
        return snap

    def restore(self, snap: dict[str, np.ndarray]) -> None:
        """Continue from a :meth:`snapshot` of a farm with the same config."""
        shape = (self.grid.Nx, self.grid.Ny)
        for key in ("u", "v", "p"):
            if np.shape(snap[key]) != shape or not np.all(np.isfinite(snap[key])):
                raise ValueError(f"snapshot field {key!r} does not fit this grid {shape}")
        for key in ("ct_applied", "ct_command"):
            if np.shape(snap[key]) != (self.n_turbines,):
                raise ValueError(f"snapshot {key!r} does not have {self.n_turbines} entries")
        self.flow.u[...] = snap["u"]
        self.flow.v[...] = snap["v"]
        self.flow.p[...] = snap["p"]
        self.time_s = float(snap["time_s"])
        self.ct_applied = np.array(snap["ct_applied"], dtype=float)
        self.ct_command = np.array(snap["ct_command"], dtype=float)
        if self.inflow is not None:
            self.inflow.set_state(snap)
        if self.rotor is not None:
            self.rotor.set_state(snap)
            self._rotor_power_W = np.array(snap["rotor_power"], dtype=float)
