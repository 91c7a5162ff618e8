"""Put an imported layout into the solver's domain, keeping the base scenario's margins and grid.

Convention: our flow runs along +x. A meteorological wind direction θ (wind *from* θ, clockwise
from north; x east, y north) blows along ``(−sin θ, −cos θ)``, so θ = 270° needs no rotation and
any other θ is rotated onto +x about the origin before the layout is shifted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wfdmpc.config import Scenario, scenario_from_dict
from wfdmpc.layout.common import ImportedFarm

ALONG_X_DEG = 270.0  # wind from the west = flow along +x


def rotate_to_flow_x(x_m: np.ndarray, y_m: np.ndarray,
                     wind_direction_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates in a frame whose +x is the flow direction of ``wind_direction_deg``."""
    theta = math.radians(wind_direction_deg)
    phi = math.atan2(-math.cos(theta), -math.sin(theta))  # flow angle from +x (east)
    c, s = math.cos(phi), math.sin(phi)
    return x_m * c + y_m * s, -x_m * s + y_m * c


@dataclass
class Margins:
    """Distances (m) from the turbines to the domain edges, and the grid spacing, of a scenario."""

    upstream_m: float
    downstream_m: float
    lateral_m: float
    dx_m: float
    dy_m: float

    @classmethod
    def of(cls, scenario: Scenario) -> Margins:
        mesh, t = scenario.plant.mesh, scenario.plant.turbines
        lateral = min(min(t.y), mesh.Ly - max(t.y))
        return cls(min(t.x), mesh.Lx - max(t.x), lateral, mesh.dx_m, mesh.dy_m)


@dataclass
class ImportResult:
    scenario: Scenario
    notes: list[str] = field(default_factory=list)


def _nodes(length_m: float, spacing_m: float) -> int:
    return math.ceil(length_m / spacing_m - 1e-9) + 1


def farm_to_scenario(farm: ImportedFarm, base: Scenario) -> ImportResult:
    """A validated scenario: ``base`` with the farm's turbines, site values and a fitted domain.

    The first row sits at the base's upstream margin; the domain is sized to the base's
    downstream and lateral margins, rounded up to whole cells of the base's spacing (dx, dy kept),
    with the farm centred across the flow. Turbine order is the file's.
    """
    notes = list(farm.notes)
    x = np.asarray(farm.x_m, dtype=float)
    y = np.asarray(farm.y_m, dtype=float)
    direction = ALONG_X_DEG if farm.wind_direction_deg is None else farm.wind_direction_deg
    if not math.isclose(direction % 360.0, ALONG_X_DEG, abs_tol=1e-9):
        x, y = rotate_to_flow_x(x, y, direction)
        notes.append(f"wind direction {direction:g}° (not 270°): layout rotated by "
                     f"{(direction - ALONG_X_DEG) % 360.0:g}° so the flow runs along +x")
    m = Margins.of(base)
    span_x, span_y = float(np.ptp(x)), float(np.ptp(y))
    nx = _nodes(m.upstream_m + span_x + m.downstream_m, m.dx_m)
    ny = _nodes(2 * m.lateral_m + span_y, m.dy_m)
    Lx, Ly = (nx - 1) * m.dx_m, (ny - 1) * m.dy_m
    xs = x - x.min() + m.upstream_m
    ys = y - y.min() + (Ly - span_y) / 2
    data = base.model_dump()
    data["name"] = farm.name
    data["description"] = f"imported from {farm.source} ({farm.format}); base {base.name}"
    plant = data["plant"]
    plant["mesh"].update(Lx=round(Lx, 6), Ly=round(Ly, 6), Nx=nx, Ny=ny)
    turbines = plant["turbines"]
    turbines["x"] = [round(float(v), 3) for v in xs]
    turbines["y"] = [round(float(v), 3) for v in ys]
    if farm.diameter_m is not None:
        turbines["diameter"] = farm.diameter_m
    if farm.rated_power_W is not None and turbines["rated_power_W"] > 0:
        turbines["rated_power_W"] = farm.rated_power_W
    site = plant["site"]
    for attr, key in (("u_inf_mps", "u_inf"), ("turbulence_intensity", "turbulence_intensity"),
                      ("rho_kg_m3", "rho_air_kgm3")):
        value = getattr(farm, attr)
        if value is not None:
            site[key] = float(value)
        else:
            notes.append(f"the file gives no {key}: keeping the base's {site[key]:g}")
    site["v_inf"] = 0.0
    scenario = scenario_from_dict(data, f"layout imported from {farm.source}")
    notes.append(f"{len(xs)} turbines; domain {Lx:.1f} m × {Ly:.1f} m, {nx} × {ny} nodes "
                 f"(dx {m.dx_m:.2f} m, dy {m.dy_m:.2f} m from {base.name}); turbine order as "
                 "in the file")
    return ImportResult(scenario, notes)
