"""Import farm layouts from FLORIS v4 and windIO files into validated scenarios."""

from __future__ import annotations

from pathlib import Path

from wfdmpc.config import DEFAULT_SCENARIO, Scenario, load_scenario
from wfdmpc.layout.common import ImportedFarm, LayoutError, read_yaml
from wfdmpc.layout.floris import is_floris, read_floris
from wfdmpc.layout.translate import ImportResult, farm_to_scenario, rotate_to_flow_x
from wfdmpc.layout.windio import is_windio, read_windio


def read_layout(path: Path) -> ImportedFarm:
    """The farm of a FLORIS v4 input file or a windIO plant file (format from the keys)."""
    path = Path(path)
    data = read_yaml(path)
    source = str(path)
    if is_floris(data):
        return read_floris(data, source)
    if is_windio(data):
        return read_windio(data, source)
    keys = ", ".join(sorted(data)) if isinstance(data, dict) else type(data).__name__
    raise LayoutError(f"{source}: neither a FLORIS v4 input (needs 'farm.layout_x') nor a windIO "
                      "plant file (needs 'wind_farm', or 'layouts' and 'turbines' of a "
                      f"plant_wind_farm file); top-level keys: {keys}")


def import_layout(path: Path, base: str | Path | Scenario = DEFAULT_SCENARIO) -> ImportResult:
    """``path`` as a scenario derived from ``base`` (built-in name, TOML path or Scenario)."""
    base_scenario = base if isinstance(base, Scenario) else load_scenario(base)
    return farm_to_scenario(read_layout(path), base_scenario)


__all__ = ["ImportResult", "ImportedFarm", "LayoutError", "farm_to_scenario", "import_layout",
           "read_layout", "rotate_to_flow_x"]
