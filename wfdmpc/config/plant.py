"""Scenario sections of the plant: mesh, site (inflow and turbulence model), turbines, time.

Every WFSim case parameter is settable here, under the keys WFSim users know (DESIGN §2).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import model_validator

from wfdmpc.config.base import Section, field


def nearest_node(coord_m: float, spacing_m: float, count: int) -> int:
    """Index of the node of ``linspace(0, (count-1)*spacing_m, count)`` nearest to ``coord_m``.

    Ties go to the lower index (MATLAB's ``min`` picks the earliest entry, and WFSim uses it to
    place rotors), so plant and config agree on which cells a rotor covers.
    """
    k = math.ceil(coord_m / spacing_m - 0.5)  # round half down
    return min(max(k, 0), count - 1)


def rotor_rows(y_m: float, diameter_m: float, spacing_m: float, count: int) -> range:
    """Primary-grid rows covered by a rotor at ``y_m`` (nearest to y-D/2 .. nearest to y+D/2)."""
    lo = nearest_node(y_m - diameter_m / 2, spacing_m, count)
    hi = nearest_node(y_m + diameter_m / 2, spacing_m, count)
    return range(lo, hi + 1)


class MeshConfig(Section):
    Lx: float = field(doc="domain length along the flow", unit="m", gt=0.0, le=1e5)
    Ly: float = field(doc="domain width across the flow", unit="m", gt=0.0, le=1e5)
    Nx: int = field(doc="primary grid nodes along x", ge=5, le=4000)
    Ny: int = field(doc="primary grid nodes along y", ge=5, le=4000)

    @property
    def dx_m(self) -> float:
        return self.Lx / (self.Nx - 1)

    @property
    def dy_m(self) -> float:
        return self.Ly / (self.Ny - 1)


class SiteConfig(Section):
    u_inf: float = field(doc="mean inflow speed along x", unit="m/s", gt=0.0, le=40.0)
    v_inf: float = field(0.0, doc="mean inflow speed along y", unit="m/s", ge=-20.0, le=20.0)
    rho_air_kgm3: float = field(1.2, doc="air density", unit="kg/m^3", ge=0.5, le=2.0)
    lm_slope: float = field(0.05, doc="mixing-length growth rate behind a rotor", ge=0.0, le=1.0)
    d_lower: float = field(140.0, doc="mixing length starts this far behind a rotor", unit="m",
                           ge=0.0, le=1e5)
    d_upper: float = field(1000.0, doc="mixing length ends this far behind a rotor", unit="m",
                           gt=0.0, le=1e5)
    turbulence_intensity: float = field(
        0.0, doc="inflow turbulence intensity sigma_u/u_inf (0 = steady inflow)", ge=0.0, le=0.5)
    turbulence_seed: int = field(0, doc="seed of the inflow turbulence", ge=0, le=2**32 - 1)
    turbulence_time_s: float = field(
        30.0, doc="temporal correlation time of the inflow turbulence", unit="s", gt=0.0, le=3600.0)
    turbulence_length_m: float = field(
        300.0, doc="lateral correlation length of the inflow turbulence", unit="m", gt=0.0,
        le=1e5)

    @model_validator(mode="after")
    def _mixing_window(self) -> SiteConfig:
        if self.d_upper <= self.d_lower:
            raise ValueError(
                f"d_upper ({self.d_upper} m) must be greater than d_lower ({self.d_lower} m)")
        return self


class TurbinesConfig(Section):
    x: list[float] = field(doc="turbine x positions (hub), turbine order = WT1, WT2, ...",
                           unit="m")
    y: list[float] = field(doc="turbine y positions (hub)", unit="m")
    diameter: float = field(126.4, doc="rotor diameter", unit="m", gt=0.0, le=400.0)
    powerscale: float = field(0.99, doc="WFSim power scaling factor", gt=0.0, le=2.0)
    forcescale: float = field(1.9, doc="WFSim force scaling factor", gt=0.0, le=5.0)
    rated_power_W: float = field(5e6, doc="rated power cap (0 disables the cap)", unit="W",
                                 ge=0.0, le=1e8)
    ct_min: float = field(0.1, doc="lowest local thrust coefficient C'_T", ge=0.0, le=10.0)
    ct_max: float = field(2.0, doc="highest local thrust coefficient C'_T", gt=0.0, le=10.0)
    ct_initial: float = field(2.0, doc="C'_T held during spin-up and at the start", ge=0.0,
                              le=10.0)
    tau_s: float = field(5.0, doc="first-order lag of the applied C'_T behind the command",
                         unit="s", ge=0.0, le=600.0)

    @model_validator(mode="after")
    def _consistent(self) -> TurbinesConfig:
        if len(self.x) != len(self.y):
            raise ValueError(f"x has {len(self.x)} entries but y has {len(self.y)}")
        if not self.x:
            raise ValueError("at least one turbine is needed")
        if self.ct_max <= self.ct_min:
            raise ValueError(f"ct_max ({self.ct_max}) must exceed ct_min ({self.ct_min})")
        return self

    @property
    def count(self) -> int:
        return len(self.x)


class TimeConfig(Section):
    h: float = field(1.0, doc="plant and control time step", unit="s", gt=0.0, le=10.0)
    momentum_dt_factor: float = field(
        0.5, doc="WFSim's time-term step as a fraction of h (WFSim: 0.5, i.e. dt* = h/2; "
        "1 = plain backward Euler)", gt=0.0, le=1.0)
    spinup_s: float = field(
        600.0, doc="simulated time at ct_initial before control starts (wakes must cross the "
        "farm)", unit="s", ge=0.0, le=1e5)


class NumericsConfig(Section):
    stress_stencil: Literal["symmetric", "wfsim"] = field(
        "symmetric", doc="mixing-length stress stencil: 'symmetric' (mirror-symmetric in y) or "
        "'wfsim' (WFSim's own: south-face |du/dy| one node downstream, v uses the u-row l_m)")
    first_step_relaxation: float = field(
        1.0, doc="share of the first step's solution kept when starting from uniform flow "
        "(WFSim: 0.1; 1 = none)", gt=0.0, le=1.0)
    outer_iterations: int = field(
        1, doc="momentum/pressure-correction passes per step at a fixed linearisation (1 = "
        "incremental projection; more converge to WFSim's coupled solve)", ge=1, le=20)


class PlantConfig(Section):
    mesh: MeshConfig
    site: SiteConfig
    turbines: TurbinesConfig
    time: TimeConfig = field(default_factory=TimeConfig, doc="time stepping")
    numerics: NumericsConfig = field(default_factory=NumericsConfig,
                                     doc="flow-solver choices (defaults are the project's model)")

    @model_validator(mode="after")
    def _turbines_fit(self) -> PlantConfig:
        m, t = self.mesh, self.turbines
        radius = t.diameter / 2
        for i, (x, y) in enumerate(zip(t.x, t.y, strict=True)):
            if not (0.0 < x < m.Lx):
                raise ValueError(
                    f"turbines.x[{i}] = {x} m is outside the domain (allowed: 0 < x < Lx = {m.Lx})")
            if not (radius <= y <= m.Ly - radius):
                raise ValueError(
                    f"turbines.y[{i}] = {y} m puts the rotor outside the domain (allowed: "
                    f"D/2 = {radius} ≤ y ≤ Ly - D/2 = {m.Ly - radius})")
        if m.dy_m > t.diameter / 2:
            raise ValueError(
                f"mesh too coarse to resolve a rotor: dy = Ly/(Ny-1) = {m.dy_m:.1f} m gives fewer "
                f"than 2 cells across D = {t.diameter} m (need Ny ≥ "
                f"{int(2 * m.Ly / t.diameter) + 2})")
        if m.dx_m > t.diameter:
            raise ValueError(
                f"mesh too coarse along x: dx = Lx/(Nx-1) = {m.dx_m:.1f} m exceeds D = "
                f"{t.diameter} m (need Nx ≥ {int(m.Lx / t.diameter) + 2})")
        # The rotor's cells must be unknowns of the flow solver: its x column at least two nodes
        # from the inflow (node 1 carries the inflow value) and one from the outflow, its rows
        # off the two side rows of ghost values.
        for i, (x, y) in enumerate(zip(t.x, t.y, strict=True)):
            col = nearest_node(x, m.dx_m, m.Nx)
            if not (2 <= col <= m.Nx - 2):
                raise ValueError(
                    f"turbines.x[{i}] = {x} m is too close to the inflow or outflow boundary: its "
                    f"rotor column is node {col}, allowed nodes 2..{m.Nx - 2} (x between about "
                    f"{1.5 * m.dx_m:.1f} m and {m.Lx - 1.5 * m.dx_m:.1f} m)")
            rows = rotor_rows(y, t.diameter, m.dy_m, m.Ny)
            if rows.start < 1 or rows.stop - 1 > m.Ny - 2:
                raise ValueError(
                    f"turbines.y[{i}] = {y} m puts rotor rows {rows.start}..{rows.stop - 1} on the "
                    f"side boundary (allowed rows 1..{m.Ny - 2}); move it at least one cell "
                    f"(dy = {m.dy_m:.1f} m) further from the side")
        return self
