"""Scenario keys that were renamed or moved: old files and ``--set`` overrides keep working.

:data:`RENAMED_KEYS` maps an old dotted key to its new one. :func:`migrate_keys` rewrites a
scenario dict (as read from TOML) before validation; giving both the old and the new key is
refused with a message naming both.
"""

from __future__ import annotations

from typing import Any

from wfdmpc.config.base import ScenarioError
from wfdmpc.config.distributed import MOVED_TO_ADMM

# old dotted key -> new dotted key
RENAMED_KEYS: dict[str, str] = {
    **{f"distributed.{k}": f"distributed.admm.{k}" for k in MOVED_TO_ADMM},
    "plant.site.rho": "plant.site.rho_air_kgm3",  # air density; rho alone was also ADMM's ρ
    "sensors.speed_noise_ms": "sensors.speed_noise_mps",  # m/s; _ms means milliseconds
}


def new_key(key: str) -> str:
    """The current name of the dotted ``key`` (itself when it was never renamed)."""
    return RENAMED_KEYS.get(key, key)


def migrate_keys(data: dict[str, Any], source: str = "scenario") -> dict[str, Any]:
    """A copy of ``data`` with every old key of :data:`RENAMED_KEYS` moved to its new place."""
    out = _copy(data)
    for old, new in RENAMED_KEYS.items():
        *old_path, old_leaf = old.split(".")
        parent = _node(out, old_path)
        if parent is None or old_leaf not in parent:
            continue
        value = parent.pop(old_leaf)
        *new_path, new_leaf = new.split(".")
        target = _node(out, new_path, create=True)
        if target is None:
            raise ScenarioError(f"{source}: '{old}' is now '{new}', whose section is not a table")
        if new_leaf in target:
            raise ScenarioError(f"{source}: '{old}' and '{new}' both given; '{old}' is the old "
                                f"name of '{new}': keep only '{new}'")
        target[new_leaf] = value
    return out


def _copy(data: Any) -> Any:
    return {k: _copy(v) for k, v in data.items()} if isinstance(data, dict) else data


def _node(data: dict[str, Any], path: list[str], create: bool = False) -> dict[str, Any] | None:
    node: Any = data
    for part in path:
        if not isinstance(node, dict):
            return None
        if part not in node and create:
            node[part] = {}
        node = node.get(part)
    return node if isinstance(node, dict) else None
