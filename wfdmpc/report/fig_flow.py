"""The flow field of the spun-up farm with numbered rotors (paper Fig. 4)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.patches as mpatches
import matplotlib.pyplot as plt
import numpy as np

from plant import spun_up_farm
from wfdmpc.config import Scenario
from wfdmpc.report.style import REPRESENTATIVE, save


def flow_field_figure(scenario: Scenario, path: Path) -> Path:
    """u (m/s) over the domain after the scenario's spin-up, rotors as lines, WT numbers.

    The farm comes from :func:`plant.spun_up_farm`, i.e. from the spin-up cache when the run
    (or its sweep) created it; otherwise the spin-up is computed here.
    """
    farm = spun_up_farm(scenario.plant)
    turbines = scenario.plant.turbines
    # column 0 of u is a dummy copy of the inflow column (see plant.grid); leave it out
    x_m, y_m, u = farm.x_u[1:], farm.y_u, farm.u_mps[1:, :]
    mesh = scenario.plant.mesh
    aspect = mesh.Ly / mesh.Lx
    width = 11.0
    fig, ax = plt.subplots(figsize=(width, max(3.2, min(8.0, width * aspect * 0.95 + 1.0))))
    pcm = ax.pcolormesh(x_m, y_m, u.T, cmap="viridis", shading="nearest")
    fig.colorbar(pcm, ax=ax, label="u (m/s)", pad=0.01, fraction=0.04)
    radius = turbines.diameter / 2
    n = turbines.count
    font = 8 if n <= 16 else 6.5
    for i, (x, y) in enumerate(zip(turbines.x, turbines.y, strict=True)):
        ax.plot([x, x], [y - radius, y + radius], color="black", lw=2.0, solid_capstyle="butt")
        ax.text(x + 0.12 * radius, y + 1.05 * radius, f"{i + 1}", color="white", fontsize=font,
                ha="left", va="bottom", fontweight="bold")
    if n >= REPRESENTATIVE.stop:  # outline the paper's representative line WT25-WT32
        xs = np.asarray(turbines.x)[list(REPRESENTATIVE)]
        ys = np.asarray(turbines.y)[list(REPRESENTATIVE)]
        pad, top = 1.6 * radius, 2.8 * radius  # the box also encloses the numbers
        ax.add_patch(mpatches.Rectangle(
            (xs.min() - pad, ys.min() - pad), xs.max() - xs.min() + 2 * pad,
            ys.max() - ys.min() + pad + top, fill=False, ls="--", lw=1.2, ec="white"))
        ax.text(xs.max() + pad, ys.mean(), " WT25–WT32", color="white", fontsize=8,
                va="center", ha="left", fontweight="bold")
    ax.set_aspect("equal")
    ax.set_xlim(x_m[0], mesh.Lx)
    ax.set_ylim(0.0, mesh.Ly)
    ax.set_xlabel("x along the flow (m)")
    ax.set_ylabel("y across the flow (m)")
    ax.grid(False)
    ax.set_title(f"{scenario.name}: streamwise velocity u after {scenario.plant.time.spinup_s:g} s"
                 f" of spin-up at C'_T = {turbines.ct_initial:g}\n{n} turbines (black: rotor "
                 f"discs, D = {turbines.diameter:g} m), inflow {scenario.plant.site.u_inf:g} m/s "
                 "from the left")
    return save(fig, path)
