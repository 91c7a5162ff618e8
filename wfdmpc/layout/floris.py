"""FLORIS v4 input files: ``farm.layout_x/layout_y/turbine_type`` and ``flow_field``."""

from __future__ import annotations

from typing import Any

from wfdmpc.layout.common import (
    ImportedFarm,
    LayoutError,
    get_key,
    number,
    number_list,
)

# FLORIS's turbine library (floris/turbine_library/*.yaml): rotor diameter (m), rated power (W).
FLORIS_TURBINE_LIBRARY: dict[str, tuple[float, float]] = {
    "nrel_5MW": (126.0, 5e6),
    "iea_3MW": (130.0, 3.3e6),
    "iea_10MW": (198.0, 10e6),
    "iea_15MW": (242.24, 15e6),
    "iea_22MW": (284.0, 22e6),
}


def is_floris(data: Any) -> bool:
    return isinstance(data, dict) and isinstance(data.get("farm"), dict) and \
        "layout_x" in data["farm"]


def _turbine(entry: Any, key: str, source: str) -> tuple[float | None, float | None, str]:
    """(diameter, rated power, description) of one ``turbine_type`` entry."""
    if isinstance(entry, dict):
        d = number(get_key(entry, "rotor_diameter", f"{source}: {key}"), f"{key}.rotor_diameter",
                   source, positive=True)
        rated = entry.get("power_thrust_table", {}).get("rated_power") if isinstance(
            entry.get("power_thrust_table"), dict) else None
        rated_W = number(rated, f"{key}.power_thrust_table.rated_power", source,
                         positive=True) if rated is not None else None
        return d, rated_W, str(entry.get("turbine_type", "inline turbine"))
    if isinstance(entry, str):
        if entry in FLORIS_TURBINE_LIBRARY:
            d, rated_W = FLORIS_TURBINE_LIBRARY[entry]
            return d, rated_W, entry
        return None, None, entry
    raise LayoutError(f"{source}: '{key}' must be a turbine name or an inline turbine "
                      f"definition; got {entry!r}")


def read_floris(data: dict, source: str) -> ImportedFarm:
    """The farm of a FLORIS v4 input dict (as loaded from its YAML)."""
    x = number_list(get_key(data, "farm.layout_x", source), "farm.layout_x", source)
    y = number_list(get_key(data, "farm.layout_y", source), "farm.layout_y", source)
    if len(x) != len(y):
        raise LayoutError(f"{source}: 'farm.layout_x' has {len(x)} entries but "
                          f"'farm.layout_y' has {len(y)}")
    farm = ImportedFarm(source=source, format="FLORIS v4", name=str(data.get("name") or "floris"),
                        x_m=x, y_m=y)
    types = get_key(data, "farm.turbine_type", source)
    if not isinstance(types, list) or len(types) not in (1, len(x)):
        raise LayoutError(f"{source}: 'farm.turbine_type' must be a list of 1 or {len(x)} "
                          f"entries; got {types!r}")
    specs = {(d, p, n) for d, p, n in (_turbine(t, f"farm.turbine_type[{i}]", source)
                                       for i, t in enumerate(types))}
    diameters = {d for d, _, _ in specs}
    if len(diameters) > 1:
        raise LayoutError(f"{source}: 'farm.turbine_type' mixes rotor diameters "
                          f"{sorted(d for d in diameters if d is not None)}; the wake model "
                          "here has one diameter for all turbines")
    d, rated_W, name = next(iter(specs))
    farm.diameter_m, farm.rated_power_W = d, rated_W
    if d is None:
        farm.notes.append(f"turbine type '{name}' is not in the FLORIS library table and has no "
                          "inline definition: keeping the base scenario's rotor diameter and "
                          "rated power")
    flow = get_key(data, "flow_field", source, default={})
    if not isinstance(flow, dict):
        raise LayoutError(f"{source}: 'flow_field' must be a mapping")
    for key, attr, positive in (("wind_speeds", "u_inf_mps", True),
                                ("turbulence_intensities", "turbulence_intensity", False),
                                ("wind_directions", "wind_direction_deg", False)):
        if key not in flow:
            continue
        values = number_list(flow[key], f"flow_field.{key}", source)
        if positive:
            number(values[0], f"flow_field.{key}[0]", source, positive=True)
        setattr(farm, attr, values[0])
        if len(values) > 1:
            farm.notes.append(f"flow_field.{key} has {len(values)} entries: using the first, "
                              f"{values[0]:g}")
    if "air_density" in flow:
        farm.rho_kg_m3 = number(flow["air_density"], "flow_field.air_density", source,
                                positive=True)
    return farm
