"""FLORIS v4 input files: ``farm.layout_x/layout_y/turbine_type`` and ``flow_field``.

FLORIS v3 files are recognised (``floris_version: v3…``, or v3's singular
``flow_field.turbulence_intensity``) and refused with the way to convert them: their turbine
definitions use v3's power/thrust tables and reading them as v4 would be wrong. A turbine type is
taken from an inline definition or from :data:`FLORIS_TURBINE_LIBRARY`; an unknown name is
refused, never replaced by the base scenario's rotor.
"""

from __future__ import annotations

from typing import Any

from wfdmpc.layout.common import (
    ImportedFarm,
    LayoutError,
    get_key,
    number,
    number_list,
)

# FLORIS v4's turbine library (floris/turbine_library/<name>.yaml, FLORIS 4.x): rotor diameter
# (m, "rotor_diameter"), rated power (W, the name's rating) and hub height (m, "hub_height").
FLORIS_TURBINE_LIBRARY: dict[str, tuple[float, float, float]] = {
    "nrel_5MW": (125.88, 5e6, 90.0),
    "iea_10MW": (198.0, 10e6, 119.0),
    "iea_15MW": (242.24, 15e6, 150.0),
    "iea_15MW_multi_dim_cp_ct": (242.24, 15e6, 150.0),
    "iea_15MW_floating_multi_dim_cp_ct": (242.24, 15e6, 150.0),
}
CONVERTER = "floris/convert_floris_input_v3_to_v4.py"  # ships with FLORIS 4


def is_floris(data: Any) -> bool:
    return isinstance(data, dict) and isinstance(data.get("farm"), dict) and \
        "layout_x" in data["farm"]


def floris_v3_evidence(data: dict) -> str | None:
    """Why ``data`` is a FLORIS v3 input, or None."""
    version = str(data.get("floris_version", ""))
    if version.lower().lstrip("v").startswith("3"):
        return f"floris_version: {version}"
    flow = data.get("flow_field")
    if isinstance(flow, dict) and "turbulence_intensity" in flow and \
            "turbulence_intensities" not in flow:
        return "flow_field.turbulence_intensity (v4 names it turbulence_intensities)"
    return None


def _turbine(entry: Any, key: str, source: str
             ) -> tuple[float, float | None, float | None, str]:
    """(diameter m, rated power W, hub height m, name) of one ``turbine_type`` entry."""
    if isinstance(entry, dict):
        d = number(get_key(entry, "rotor_diameter", f"{source}: {key}"), f"{key}.rotor_diameter",
                   source, positive=True)
        table = entry.get("power_thrust_table")
        rated_W = None
        if isinstance(table, dict) and table.get("rated_power") is not None:
            rated_W = number(table["rated_power"], f"{key}.power_thrust_table.rated_power",
                             source, positive=True)
        elif isinstance(table, dict) and isinstance(table.get("power"), list) and table["power"]:
            # FLORIS v4 tabulates power in kW; its largest value is the rating
            curve = number_list(table["power"], f"{key}.power_thrust_table.power", source)
            rated_W = 1e3 * max(curve)
        hub = entry.get("hub_height")
        hub_m = number(hub, f"{key}.hub_height", source, positive=True) if hub is not None \
            else None
        return d, rated_W, hub_m, str(entry.get("turbine_type", "inline turbine"))
    if isinstance(entry, str):
        if entry in FLORIS_TURBINE_LIBRARY:
            d, rated_W, hub_m = FLORIS_TURBINE_LIBRARY[entry]
            return d, rated_W, hub_m, entry
        raise LayoutError(
            f"{source}: '{key}' = '{entry}' is a turbine type this importer does not know "
            f"(known: {', '.join(FLORIS_TURBINE_LIBRARY)}); give its definition inline "
            "(rotor_diameter, hub_height, power_thrust_table) instead of the name — its rotor "
            "is not replaced by the base scenario's")
    raise LayoutError(f"{source}: '{key}' must be a turbine name or an inline turbine "
                      f"definition; got {entry!r}")


def read_floris(data: dict, source: str) -> ImportedFarm:
    """The farm of a FLORIS v4 input dict (as loaded from its YAML)."""
    v3 = floris_v3_evidence(data)
    if v3 is not None:
        raise LayoutError(
            f"{source}: a FLORIS v3 input ({v3}); only FLORIS v4 inputs are read. Convert it "
            f"with FLORIS 4's {CONVERTER} (python convert_floris_input_v3_to_v4.py FILE), then "
            "import the v4 file")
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
    specs = {_turbine(t, f"farm.turbine_type[{i}]", source) for i, t in enumerate(types)}
    if len({(d, p) for d, p, _, _ in specs}) > 1:
        raise LayoutError(f"{source}: 'farm.turbine_type' mixes turbines "
                          f"{sorted(n for *_, n in specs)}; the wake model here has one rotor "
                          "diameter and rating for all turbines")
    d, rated_W, hub_m, name = next(iter(specs))
    farm.diameter_m, farm.rated_power_W, farm.hub_height_m = d, rated_W, hub_m
    farm.turbine_name = name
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
