"""Built-in scenarios: the WFSim 9-turbine case and the paper's 64-turbine 8x8 farm.

Turbine order follows the paper: WT1-WT8 are the first line along the flow (same y, upstream to
downstream), WT9-WT16 the next line, and so on; WT25-WT32 are the fourth line.
"""

from __future__ import annotations

import copy
import math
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
PAPER_WARMUP_S = 300.0  # the protocol's warm-up: 60 lag constants, ~2 farm transit times of wakes


# The paper's mesh margins (m) beyond the first/last turbine and its cell size (m): a larger
# farm at the same spacing gets the same margins and resolution.
_PAPER_LX_M, _PAPER_LY_M, _PAPER_NX, _PAPER_NY = 5678.8, 3454.4, 225, 92
_MARGIN_X_M = _PAPER_LX_M - (_PAPER_X0_M + (_PAPER_ROWS - 1) * _PAPER_DX_M)
_MARGIN_Y_M = _PAPER_LY_M - (_PAPER_Y0_M + (_PAPER_ROWS - 1) * _PAPER_DY_M)


def _grid_layout(lines: int, per_line: int, count: int) -> tuple[list[float], list[float]]:
    """``count`` turbines on ``lines`` lines of ``per_line`` at the paper's spacing, numbered
    line by line along the flow (the paper's order); the last line may be short."""
    xs: list[float] = []
    ys: list[float] = []
    for line in range(lines):  # a line = turbines at the same y, numbered along the flow
        for k in range(per_line):
            if len(xs) == count:
                break
            xs.append(round(_PAPER_X0_M + k * _PAPER_DX_M, 3))
            ys.append(round(_PAPER_Y0_M + line * _PAPER_DY_M, 3))
    return xs, ys


def _paper_layout() -> tuple[list[float], list[float]]:
    return _grid_layout(_PAPER_ROWS, _PAPER_ROWS, _PAPER_ROWS**2)


def _mesh_for(lines: int, per_line: int) -> dict[str, Any]:
    """The paper's mesh grown to a ``lines`` × ``per_line`` farm (same margins, same cells)."""
    if (lines, per_line) == (_PAPER_ROWS, _PAPER_ROWS):
        return {"Lx": _PAPER_LX_M, "Ly": _PAPER_LY_M, "Nx": _PAPER_NX, "Ny": _PAPER_NY}
    Lx = _PAPER_X0_M + (per_line - 1) * _PAPER_DX_M + _MARGIN_X_M
    Ly = _PAPER_Y0_M + (lines - 1) * _PAPER_DY_M + _MARGIN_Y_M
    return {"Lx": round(Lx, 3), "Ly": round(Ly, 3), "Nx": round(Lx / (_PAPER_LX_M / _PAPER_NX)),
            "Ny": round(Ly / (_PAPER_LY_M / _PAPER_NY))}


def _paper(u_inf: float, lines: int = _PAPER_ROWS, per_line: int = _PAPER_ROWS,
           count: int | None = None, name: str | None = None) -> dict[str, Any]:
    count = lines * per_line if count is None else count
    xs, ys = _grid_layout(lines, per_line, count)
    return {
        "name": name or f"paper-{u_inf:g}ms",
        "description": f"Zhong et al.: {count} turbines ({lines}x{per_line}"
                       f"{'' if count == lines * per_line else ', last line short'}) at the "
                       f"paper's spacing, {u_inf:g} m/s mean inflow, ambient (Taylor) turbulence "
                       "of intensity 0.1, 5 MW rated cap; the paper's protocol: 300 s warm-up "
                       "under w = 0 before the measured window, the known reference over the "
                       "horizon",
        "plant": {
            "mesh": _mesh_for(lines, per_line),
            "site": {"u_inf": u_inf, "v_inf": 0.0, "rho_air_kgm3": 1.2, "lm_slope": 0.05,
                     "d_lower": 140.0, "d_upper": 1000.0, "turbulence_intensity": 0.1,
                     "turbulence_model": "ambient"},
            "turbines": {"x": xs, "y": ys, "diameter": 126.4, "powerscale": 0.99,
                         "forcescale": 1.9, "rated_power_W": 5e6},
            "time": {"h": 1.0},
        },
        # The paper measures "900 s after the WF operation stabilization" and its MPC, like
        # WFSim's, works on the known reference; causal: --set reference.horizon_preview=hold
        "run": {"warmup_s": PAPER_WARMUP_S},
        "reference": {"horizon_preview": "oracle"},
    }


def grid_farm_dict(count: int, u_inf: float = 9.0) -> dict[str, Any]:
    """A farm of ``count`` turbines on a near-square grid at the paper's spacing (benchmarks of
    sizes without a built-in farm; 1024 → 32 × 32)."""
    if not 1 <= count <= 4096:
        raise ValueError(f"count = {count} is out of range (allowed: 1..4096)")
    per_line = math.ceil(math.sqrt(count))
    lines = math.ceil(count / per_line)
    return _paper(u_inf, lines, per_line, count, name=f"grid-{count}-{u_inf:g}ms")


BUILTIN_SCENARIOS: dict[str, str] = {
    "wfsim-9turb": _WFSIM_9TURB["description"],
    "paper-9ms": "Zhong et al. 64-turbine farm at 9 m/s (the default)",
    "paper-12ms": "Zhong et al. 64-turbine farm at 12 m/s",
    "paper256-9ms": "256 turbines (16x16) at the paper's spacing and 9 m/s (scale tests)",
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
    if name == "paper256-9ms":
        return _paper(9.0, 16, 16, name="paper256-9ms")
    raise KeyError(name)
