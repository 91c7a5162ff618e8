"""windIO plant files: ``wind_farm.layouts`` (mapping or list form), ``wind_farm.turbine(s)``
and a scalar ``site.energy_resource.wind_resource``."""

from __future__ import annotations

from typing import Any

from wfdmpc.layout.common import (
    ImportedFarm,
    LayoutError,
    first_scalar,
    get_key,
    number,
    number_list,
)


def is_windio(data: Any) -> bool:
    return isinstance(data, dict) and "wind_farm" in data


def _layout(wind_farm: dict, source: str) -> tuple[Any, str]:
    """The coordinates mapping of the first layout and the key it came from."""
    layouts = get_key(wind_farm, "layouts", source + ": wind_farm")
    if isinstance(layouts, list):
        if not layouts:
            raise LayoutError(f"{source}: 'wind_farm.layouts' is an empty list")
        return get_key(layouts[0], "coordinates", source + ": wind_farm.layouts[0]"), \
            "wind_farm.layouts[0].coordinates"
    if isinstance(layouts, dict):
        if "initial_layout" in layouts:
            return get_key(layouts["initial_layout"], "coordinates",
                           source + ": wind_farm.layouts.initial_layout"), \
                "wind_farm.layouts.initial_layout.coordinates"
        if "coordinates" in layouts:
            return layouts["coordinates"], "wind_farm.layouts.coordinates"
    raise LayoutError(f"{source}: 'wind_farm.layouts' must hold 'initial_layout.coordinates' "
                      "or be a list of layouts with 'coordinates'")


def read_windio(data: dict, source: str) -> ImportedFarm:
    wind_farm = get_key(data, "wind_farm", source)
    if isinstance(wind_farm, list):  # several farms: the first one
        if not wind_farm:
            raise LayoutError(f"{source}: 'wind_farm' is an empty list")
        wind_farm = wind_farm[0]
    if not isinstance(wind_farm, dict):
        raise LayoutError(f"{source}: 'wind_farm' must be a mapping")
    coords, key = _layout(wind_farm, source)
    x = number_list(get_key(coords, "x", f"{source}: {key}"), f"{key}.x", source)
    y = number_list(get_key(coords, "y", f"{source}: {key}"), f"{key}.y", source)
    if len(x) != len(y):
        raise LayoutError(f"{source}: '{key}.x' has {len(x)} entries but '{key}.y' has {len(y)}")
    farm = ImportedFarm(source=source, format="windIO", name=str(
        wind_farm.get("name") or data.get("name") or "windio"), x_m=x, y_m=y)
    turbine_key = "turbine" if "turbine" in wind_farm else "turbines"
    turbine = wind_farm.get(turbine_key)
    if isinstance(turbine, dict) and "rotor_diameter" in turbine:
        farm.diameter_m = number(turbine["rotor_diameter"], f"wind_farm.{turbine_key}."
                                 "rotor_diameter", source, positive=True)
        rated = get_key(turbine, "performance.rated_power", source, default=None)
        if rated is not None:
            farm.rated_power_W = number(rated, f"wind_farm.{turbine_key}.performance."
                                        "rated_power", source, positive=True)
    else:
        farm.notes.append("no wind_farm.turbine.rotor_diameter: keeping the base scenario's "
                          "rotor diameter")
    resource = get_key(data, "site.energy_resource.wind_resource", source, default=None)
    if isinstance(resource, dict):
        base = "site.energy_resource.wind_resource"
        for name, attr in (("wind_speed", "u_inf_mps"),
                           ("turbulence_intensity", "turbulence_intensity"),
                           ("wind_direction", "wind_direction_deg")):
            if name not in resource:
                continue
            value = first_scalar(resource[name], f"{base}.{name}", source)
            if value is None:
                farm.notes.append(f"{base}.{name} is a distribution, not one value: keeping "
                                  "the base scenario's")
            else:
                setattr(farm, attr, value)
    return farm
