"""Built-in scenarios: the WFSim 9-turbine case and the paper's 64-turbine 8x8 farm.

Turbine order follows the paper: WT1-WT8 are the first line along the flow (same y, upstream to
downstream), WT9-WT16 the next line, and so on; WT25-WT32 are the fourth line.
"""

from __future__ import annotations

import copy
from typing import Any

# WFSim "sowfa 9 turbine" case, exactly WFSim's parameters (docs/design.md §2).
_WFSIM_9TURB: dict[str, Any] = {
    "name": "wfsim-9turb",
    "description": "WFSim's 'sowfa 9 turbine' case: steady inflow, no rated cap",
    "plant": {
        "mesh": {"Lx": 2518.8, "Ly": 1558.4, "Nx": 100, "Ny": 42},
        "site": {"u_inf": 12.0214, "v_inf": 0.0, "rho_air_kgm3": 1.2, "lm_slope": 0.05,
                 "d_lower": 140.0, "d_upper": 1000.0, "turbulence_intensity": 0.0},
        "turbines": {
            "x": [404.8, 402.4, 400.0, 1036.8, 1034.4, 1032.0, 1668.8, 1666.3, 1663.9],
            "y": [1158.4, 779.2, 400.0, 1154.3, 775.2, 396.0, 1150.3, 771.1, 391.9],
            "diameter": 126.4, "powerscale": 0.99, "forcescale": 1.9, "rated_power_W": 0.0,
        },
        "time": {"h": 1.0},
    },
}

# Paper's farm: 8 x 8 with the WFSim spacing (632 m along x, 379.2 m across) and resolution.
_PAPER_ROWS = 8
_PAPER_X0_M, _PAPER_DX_M = 404.8, 632.0
_PAPER_Y0_M, _PAPER_DY_M = 400.0, 379.2


def _paper_layout() -> tuple[list[float], list[float]]:
    xs, ys = [], []
    for line in range(_PAPER_ROWS):  # a line = turbines at the same y, numbered along the flow
        for k in range(_PAPER_ROWS):
            xs.append(round(_PAPER_X0_M + k * _PAPER_DX_M, 3))
            ys.append(round(_PAPER_Y0_M + line * _PAPER_DY_M, 3))
    return xs, ys


def _paper(u_inf: float) -> dict[str, Any]:
    xs, ys = _paper_layout()
    return {
        "name": f"paper-{u_inf:g}ms",
        "description": f"Zhong et al.: 64 turbines (8x8) at {u_inf:g} m/s mean inflow, "
                       "turbulence intensity 0.1, 5 MW rated cap",
        "plant": {
            "mesh": {"Lx": 5678.8, "Ly": 3454.4, "Nx": 225, "Ny": 92},
            "site": {"u_inf": u_inf, "v_inf": 0.0, "rho_air_kgm3": 1.2, "lm_slope": 0.05,
                     "d_lower": 140.0, "d_upper": 1000.0, "turbulence_intensity": 0.1},
            "turbines": {"x": xs, "y": ys, "diameter": 126.4, "powerscale": 0.99,
                         "forcescale": 1.9, "rated_power_W": 5e6},
            "time": {"h": 1.0},
        },
    }


BUILTIN_SCENARIOS: dict[str, str] = {
    "wfsim-9turb": _WFSIM_9TURB["description"],
    "paper-9ms": "Zhong et al. 64-turbine farm at 9 m/s (the default)",
    "paper-12ms": "Zhong et al. 64-turbine farm at 12 m/s",
}
DEFAULT_SCENARIO = "paper-9ms"


def builtin_scenario_dict(name: str) -> dict[str, Any]:
    """A fresh copy of the raw dict of built-in scenario ``name``."""
    if name == "wfsim-9turb":
        return copy.deepcopy(_WFSIM_9TURB)
    if name == "paper-9ms":
        return _paper(9.0)
    if name == "paper-12ms":
        return _paper(12.0)
    raise KeyError(name)
