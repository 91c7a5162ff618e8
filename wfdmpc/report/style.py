"""Shared figure conventions: Agg backend, sizes, labels of (w, s) runs, the representative line."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never a window

import matplotlib.pyplot as plt
import numpy as np

from wfdmpc.sweep.grid import format_weight

DPI = 120
WIDE = (11.0, 4.6)
TALL = (11.0, 7.5)
# The paper's representative turbines WT25-WT32 (the fourth line along the flow), zero-based.
REPRESENTATIVE = range(24, 32)
MW = 1e-6
KN = 1e-3

plt.rcParams.update({
    "axes.grid": True, "grid.alpha": 0.3, "axes.titlesize": 11, "axes.labelsize": 10,
    "legend.fontsize": 8.5, "xtick.labelsize": 9, "ytick.labelsize": 9,
    "figure.titlesize": 12, "axes.spines.top": False, "axes.spines.right": False,
})


def representative_turbines(n_turbines: int) -> list[int]:
    """WT25-WT32 (indices 24..31) when the farm has them, else every turbine."""
    if n_turbines >= REPRESENTATIVE.stop:
        return list(REPRESENTATIVE)
    return list(range(n_turbines))


def point_label(w: float, s: float) -> str:
    return f"w = {format_weight(w)}, s = {s:g}"


def series_colours(count: int) -> list:
    """Distinct, ordered colours (dark to light) for a series of runs."""
    cmap = plt.get_cmap("viridis")
    if count == 1:
        return [cmap(0.35)]
    return [cmap(v) for v in np.linspace(0.0, 0.85, count)]


def save(fig: plt.Figure, path: Path) -> Path:
    """Write ``fig`` as PNG at :data:`DPI` and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path
