"""Time series figures: inflow, reference, frequency (paper Fig. 5); tracking (Figs. 6, 10)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wfdmpc.report.data import RunData
from wfdmpc.report.style import MW, TALL, save, series_colours


def signals_figure(run: RunData, path: Path, title: str) -> Path:
    """Three panels over the controlled window: inflow speed, P_cmd and P_ref (MW), frequency."""
    t = run.time_s
    fig, axes = plt.subplots(3, 1, figsize=(11.0, 7.0), sharex=True)
    axes[0].plot(t, run.series["u_inflow_mps"], color="tab:blue", lw=1.0)
    axes[0].set_ylabel("inflow u (m/s)")
    axes[0].set_title("(a) lateral mean inflow speed at the inflow boundary")
    axes[1].plot(t, run.series["p_cmd_W"] * MW, color="tab:red", lw=1.2,
                 label="P_cmd (grid operator's dispatch)")
    axes[1].plot(t, run.series["p_ref_W"] * MW, color="tab:blue", lw=1.2,
                 label="P_ref (dispatch + droop + inertia, tracked by the MPC)")
    axes[1].set_ylabel("power (MW)")
    axes[1].legend(loc="best")
    axes[1].set_title("(b) power command and farm power reference")
    axes[2].plot(t, run.series["f_Hz"], color="tab:green", lw=1.0)
    axes[2].set_ylabel("frequency (Hz)")
    axes[2].set_xlabel("time since the start of control (s)")
    axes[2].set_title("(c) measured grid frequency (PMU)")
    axes[2].ticklabel_format(axis="y", useOffset=False)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def _rms_MW(run: RunData) -> float:
    value = run.summary.get("rms_tracking_error_W")
    if value is None:
        err = run.series["farm_power_W"] - run.series["p_ref_W"]
        value = float(np.sqrt(np.mean(err**2)))
    return float(value) * MW


def tracking_panels(ax_power: plt.Axes, ax_err: plt.Axes, runs: Sequence[RunData],
                    labels: Sequence[str], title: str) -> None:
    """Farm power of each run against P_ref (top) and the tracking error (bottom), MW."""
    colours = series_colours(len(runs))
    ref = runs[0]
    ax_power.plot(ref.time_s, ref.series["p_ref_W"] * MW, color="black", lw=2.2, ls="--",
                  label="P_ref", zorder=5)
    for run, label, colour in zip(runs, labels, colours, strict=True):
        rms = _rms_MW(run)
        ax_power.plot(run.time_s, run.series["farm_power_W"] * MW, color=colour, lw=1.1,
                      label=f"{label}: RMS {rms:.3g} MW")
        ax_err.plot(run.time_s, (run.series["farm_power_W"] - run.series["p_ref_W"]) * MW,
                    color=colour, lw=1.0)
    ax_err.axhline(0.0, color="black", lw=0.8)
    ax_power.set_ylabel("farm power (MW)")
    ax_err.set_ylabel("farm power − P_ref (MW)")
    ax_err.set_xlabel("time since the start of control (s)")
    ax_power.set_title(title)
    ax_power.legend(loc="best", title="RMS tracking error", title_fontsize=8.5)


def tracking_figure(groups: Sequence[tuple[str, Sequence[RunData], Sequence[str]]], path: Path,
                    title: str) -> Path:
    """One column per group (title, runs, labels): power vs P_ref above, error below."""
    cols = len(groups)
    fig, axes = plt.subplots(2, cols, figsize=(TALL[0] if cols > 1 else 11.0, 7.0),
                             sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": [2.2, 1.0]})
    for k, (group_title, runs, labels) in enumerate(groups):
        tracking_panels(axes[0, k], axes[1, k], runs, labels, group_title)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)
