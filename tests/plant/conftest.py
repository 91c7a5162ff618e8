"""Small plant cases shared by the plant tests (meshes of a few thousand cells)."""

from __future__ import annotations

from typing import Any

import pytest

from wfdmpc.config import scenario_from_dict
from wfdmpc.config.plant import PlantConfig


def small_plant(*, x: list[float] | None = None, y: list[float] | None = None,
                mesh: dict[str, Any] | None = None, site: dict[str, Any] | None = None,
                turbines: dict[str, Any] | None = None, time: dict[str, Any] | None = None,
                numerics: dict[str, Any] | None = None) -> PlantConfig:
    """One rotor 8 D behind the inflow in a 2.5 km x 1.2 km domain unless told otherwise."""
    plant: dict[str, Any] = {
        "mesh": {"Lx": 2500.0, "Ly": 1200.0, "Nx": 81, "Ny": 41, **(mesh or {})},
        "site": {"u_inf": 8.0, "v_inf": 0.0, **(site or {})},
        "turbines": {"x": x or [600.0], "y": y or [610.0], "rated_power_W": 0.0,
                     **(turbines or {})},
        "time": {"h": 1.0, "spinup_s": 0.0, **(time or {})},
    }
    if numerics:
        plant["numerics"] = numerics
    return scenario_from_dict({"plant": plant}).plant


@pytest.fixture
def make_plant():
    return small_plant
