"""What every layout reader produces, the YAML loader and the key-naming errors they share."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wfdmpc.config import ScenarioError


class LayoutError(ScenarioError):
    """A layout file was refused; the message names the file and the key."""


@dataclass
class ImportedFarm:
    """A farm as read from a file, in the file's own coordinates (m) and conventions.

    ``None`` means the file does not say (the base scenario's value is kept).
    ``wind_direction_deg`` is meteorological: where the wind comes from, clockwise from north
    (270 = from the west, flowing along +x).
    """

    source: str
    format: str
    name: str
    x_m: list[float]
    y_m: list[float]
    diameter_m: float | None = None
    rated_power_W: float | None = None
    u_inf_mps: float | None = None
    turbulence_intensity: float | None = None
    rho_kg_m3: float | None = None
    wind_direction_deg: float | None = None
    notes: list[str] = field(default_factory=list)


_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)


class _IncludeLoader:
    """PyYAML safe loading plus windIO's ``!include other.yaml`` (relative to the file)."""

    @staticmethod
    def load(path: Path) -> Any:
        import yaml

        class Loader(yaml.SafeLoader):
            pass

        # YAML 1.2 floats: PyYAML (YAML 1.1) reads "6.0e6" or "1e3" as strings
        Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))

        def include(loader: yaml.SafeLoader, node: yaml.Node) -> Any:
            target = path.parent / loader.construct_scalar(node)
            return read_yaml(target)

        Loader.add_constructor("!include", include)
        try:
            return yaml.load(path.read_text(), Loader=Loader)  # a SafeLoader subclass
        except yaml.YAMLError as err:
            raise LayoutError(f"{path}: not valid YAML: {err}") from None


def read_yaml(path: Path) -> Any:
    path = Path(path)
    if not path.exists():
        raise LayoutError(f"{path}: no such file")
    return _IncludeLoader.load(path)


_MISSING = object()


def get_key(data: Any, dotted: str, source: str, default: Any = _MISSING) -> Any:
    """``data[a][b]…`` for ``dotted = "a.b…"``; LayoutError naming the key if absent."""
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            if default is not _MISSING:
                return default
            raise LayoutError(f"{source}: missing key '{dotted}'")
        node = node[part]
    return node


def number(value: Any, key: str, source: str, *, positive: bool = False) -> float:
    """A finite float (ints accepted); LayoutError naming ``key`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise LayoutError(f"{source}: '{key}' must be a finite number; got {value!r}")
    if positive and value <= 0:
        raise LayoutError(f"{source}: '{key}' must be > 0; got {value!r}")
    return float(value)


def number_list(value: Any, key: str, source: str) -> list[float]:
    if not isinstance(value, list) or not value:
        raise LayoutError(f"{source}: '{key}' must be a non-empty list of numbers; got "
                          f"{type(value).__name__}")
    return [number(v, f"{key}[{i}]", source) for i, v in enumerate(value)]


def first_scalar(value: Any, key: str, source: str) -> float | None:
    """A number from a scalar, a one-element list, or windIO's ``{data: …}``; None if it is a
    distribution (several values), which a single scenario cannot represent."""
    if isinstance(value, dict):
        if "data" not in value:
            return None
        value = value["data"]
    while isinstance(value, list) and len(value) == 1:
        value = value[0]
    if isinstance(value, list):
        return None
    return number(value, key, source)
