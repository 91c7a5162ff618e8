"""The soak figure: live agents per step with the injected faults, and the verified C'_T gap."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wfdmpc.report.style import TALL, save


def soak_figure(run_dir: Path, faults: list[dict], h_s: float, path: Path, title: str) -> Path:
    """Two panels over simulated time: (a) live agents per ADMM step, kill/restart/freeze marks;
    (b) the largest C'_T gap of each verified step to the centralized QP over its live set."""
    rows = [json.loads(x) for x in (Path(run_dir) / "verification.jsonl").read_text()
            .splitlines() if x.strip()]
    t = np.array([r["step"] * h_s for r in rows])
    live = np.array([r["live"] for r in rows])
    fig, axes = plt.subplots(2, 1, figsize=TALL, sharex=True)
    axes[0].step(t, live, where="post", color="tab:blue", lw=1.0, label="live agents")
    colours = {"kill": "tab:red", "restart": "tab:green", "freeze": "tab:purple"}
    for kind, colour in colours.items():
        times = [f["at_s"] for f in faults if f["kind"] == kind]
        axes[0].vlines(times, live.min() - 1, live.max() + 0.5, color=colour, lw=0.6,
                       alpha=0.6, label=f"{kind} ({len(times)})")
    axes[0].set_ylabel("agents in the step")
    axes[0].legend(loc="lower left", ncols=4)
    axes[0].set_title("(a) live agents per control step, with the injected faults")
    ver = [r for r in rows if r.get("verified")]
    axes[1].semilogy([r["step"] * h_s for r in ver],
                     [max(r["max_ct_gap"], 1e-12) for r in ver], ".", ms=2, color="tab:orange")
    axes[1].axhline(1e-3, color="k", lw=0.8, ls="--", label="1e-3 (the soak's bound)")
    axes[1].set_ylabel("max |c_ADMM − c_central|")
    axes[1].set_xlabel("simulated time (s)")
    axes[1].legend(loc="upper right")
    axes[1].set_title("(b) verified steps: C'_T gap to the centralized QP over the live set")
    fig.suptitle(title)
    return save(fig, path)
