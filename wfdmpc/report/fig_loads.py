"""Load figures: normalised farm dF and eF (paper Figs. 7, 11), per-turbine dF_i and eF_i of the
representative line (Figs. 8, 9, 12, 13) and damage-equivalent loads beside dF."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wfdmpc.report.data import RunData
from wfdmpc.report.style import KN, WIDE, representative_turbines, save, series_colours


def _number(value: float | None) -> float:
    """JSON null (not available) as NaN, so the bar is simply absent."""
    return float("nan") if value is None else float(value)


def _grouped_bars(ax: plt.Axes, groups: Sequence[str], values: np.ndarray,
                  series_labels: Sequence[str], colours: Sequence, *,
                  annotate: bool = False) -> None:
    """``values`` (n_series, n_groups): one bar per series inside each group."""
    n_series, n_groups = values.shape
    width = 0.8 / n_series
    x = np.arange(n_groups)
    for k in range(n_series):
        bars = ax.bar(x + (k - (n_series - 1) / 2) * width, values[k], width * 0.95,
                      label=series_labels[k], color=colours[k])
        if annotate:
            ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1)
    ax.set_xticks(x, groups)


def normalised_loads_panel(ax: plt.Axes, runs: Sequence[RunData], labels: Sequence[str],
                           title: str) -> None:
    """dF/dF(w=0) and eF/eF(w=0) of each run as paired bars."""
    values = np.array([[_number(r.record.get(key)) for r in runs]
                       for key in ("dF_norm", "eF_norm")])
    _grouped_bars(ax, labels, values, ["dF / dF(w = 0)", "eF / eF(w = 0)"],
                  ["tab:blue", "tab:orange"], annotate=True)
    ax.axhline(1.0, color="black", lw=0.8, ls=":")
    ax.set_ylabel("normalised by the w = 0 run")
    ax.set_title(title)
    ax.legend(loc="upper center", ncols=2)
    top = float(np.nanmax(values)) if np.isfinite(values).any() else 1.0
    ax.set_ylim(0, max(1.0, top) * 1.3)


def normalised_loads_figure(groups: Sequence[tuple[str, Sequence[RunData], Sequence[str]]],
                            path: Path, title: str) -> Path:
    fig, axes = plt.subplots(1, len(groups), figsize=WIDE, squeeze=False)
    for ax, (group_title, runs, labels) in zip(axes[0], groups, strict=True):
        normalised_loads_panel(ax, runs, labels, group_title)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def turbine_loads_figure(runs: Sequence[RunData], labels: Sequence[str], path: Path,
                         title: str) -> Path:
    """(a) dF_i and (b) eF_i (kN) of the representative turbines, one bar per run."""
    idx = representative_turbines(runs[0].n_turbines)
    names = [f"WT{i + 1}" for i in idx]
    colours = series_colours(len(runs))
    fig, axes = plt.subplots(2, 1, figsize=(11.0, 7.0), sharex=True)
    for ax, key, what in ((axes[0], "dF_i_N", "(a) dynamic load dF_i"),
                          (axes[1], "eF_i_N", "(b) load deviation from the farm mean eF_i")):
        values = np.array([np.asarray(r.summary[key], dtype=float)[idx] * KN for r in runs])
        _grouped_bars(ax, names, values, labels, colours)
        ax.set_ylabel(f"{key.split('_')[0]}_i (kN)")
        ax.set_title(what)
    axes[0].legend(loc="upper right", ncols=len(runs))
    axes[0].set_ylim(0, axes[0].get_ylim()[1] * 1.2)  # room for the legend above the bars
    where = "WT25–WT32 (4th line: upstream → downstream)" if len(idx) == 8 and idx[0] == 24 \
        else "all turbines"
    fig.suptitle(f"{title} — {where}")
    fig.tight_layout()
    return save(fig, path)


def del_farm_figure(runs: Sequence[RunData], labels: Sequence[str], path: Path,
                    title: str) -> Path:
    """Farm dF and the rainflow DELs (m = 4, m = 10), each normalised by the w = 0 run."""
    base = next((r for r in runs if r.w == 0), None)
    keys = [("dF_N", "dF"), ("del_m4_N", "DEL m = 4"), ("del_m10_N", "DEL m = 10")]
    if base is None:
        raise ValueError("DEL figure needs the w = 0 run to normalise by")
    values = np.array([[float(r.summary[k]) / float(base.summary[k]) for r in runs]
                       for k, _ in keys])
    fig, ax = plt.subplots(figsize=WIDE)
    _grouped_bars(ax, labels, values, [name for _, name in keys],
                  ["tab:blue", "tab:purple", "tab:gray"])
    ax.axhline(1.0, color="black", lw=0.8, ls=":")
    ax.set_ylabel("farm sum, normalised by the w = 0 run")
    ax.set_title(title)
    ax.legend(loc="upper center", ncols=3)
    ax.set_ylim(0, max(1.0, float(np.nanmax(values))) * 1.25)
    ax.tick_params(axis="x", labelrotation=20)
    fig.tight_layout()
    return save(fig, path)


def del_turbine_figure(runs: Sequence[RunData], labels: Sequence[str], path: Path,
                       title: str) -> Path:
    """Per turbine: dF_i beside DEL_i (m = 4, m = 10), kN, one bar per run."""
    idx = representative_turbines(runs[0].n_turbines)
    names = [f"WT{i + 1}" for i in idx]
    colours = series_colours(len(runs))
    fig, axes = plt.subplots(3, 1, figsize=(11.0, 8.5), sharex=True)
    for ax, key, what in ((axes[0], "dF_i_N", "dF_i"), (axes[1], "del_m4_i_N", "DEL_i, m = 4"),
                          (axes[2], "del_m10_i_N", "DEL_i, m = 10")):
        values = np.array([np.asarray(r.summary[key], dtype=float)[idx] * KN for r in runs])
        _grouped_bars(ax, names, values, labels, colours)
        ax.set_ylabel(f"{what} (kN)")
        ax.set_title(what)
    axes[0].legend(loc="upper right", ncols=len(runs))
    axes[0].set_ylim(0, axes[0].get_ylim()[1] * 1.2)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)
