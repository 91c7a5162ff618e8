"""``wfdmpc bench admm [--agents N] --json``: a real multi-process distributed run, measured.

It launches the whole deployment (router, plant, reference, aggregator, N agent processes) on
the paper's farm at 9 m/s — its first N turbines when N < 64 — runs a short controlled window
and reports the median wall time per control step, the ADMM iterations per step and the memory
per agent process, with the verification numbers beside them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from wfdmpc.config import Scenario, scenario_from_dict
from wfdmpc.config.builtin import builtin_scenario_dict
from wfdmpc.launch import run_distributed


def bench_scenario(agents: int, duration_s: float) -> Scenario:
    data = builtin_scenario_dict("paper-9ms")
    t = data["plant"]["turbines"]
    if not 1 <= agents <= len(t["x"]):
        raise SystemExit(f"--agents {agents} is out of range (allowed: 1..{len(t['x'])})")
    t["x"], t["y"] = t["x"][:agents], t["y"][:agents]
    data["name"] = f"bench-admm-{agents}"
    data["run"] = {"duration_s": float(duration_s)}
    return scenario_from_dict(data, "benchmark scenario")


def run_bench(agents: int, duration_s: float, out: Path | None) -> dict:
    scenario = bench_scenario(agents, duration_s)
    with tempfile.TemporaryDirectory(prefix="wfdmpc-bench-admm-") as tmp:
        run_dir = out or Path(tmp) / "run"
        t0 = time.perf_counter()
        s = run_distributed(scenario, run_dir, progress=False)
        wall = time.perf_counter() - t0
    return {
        "agents": agents,
        "step_wall_s_median": s.get("step_wall_s_median"),
        "iterations_median": s.get("admm_iterations_median"),
        "rss_MB_per_agent": s.get("rss_MB_per_agent"),
        "pss_MB_per_agent": s.get("pss_MB_per_agent"),
        "step_wall_s_max": s.get("step_wall_s_max"),
        "iterations_mean": s.get("admm_iterations_mean"),
        "iterations_max": s.get("admm_iterations_max"),
        "agent_processes": s.get("agent_processes"),
        "steps": s.get("steps"),
        "verified_steps": s.get("verified_steps"),
        "max_ct_gap_vs_centralized": s.get("max_ct_gap_vs_centralized"),
        "max_rel_objective_gap": s.get("max_rel_objective_gap"),
        "admm_status_counts": s.get("admm_status_counts"),
        "messages_total": s.get("messages_total"),
        "status": s.get("status"),
        "wall_s_total": wall,
    }


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("admm", help="distributed run with N agent processes: step time, "
                       "iterations, memory")
    p.add_argument("--agents", type=int, default=64, help="number of agent processes (1..64)")
    p.add_argument("--duration", type=float, default=60.0,
                   help="controlled window in simulated seconds (default 60)")
    p.add_argument("--out", type=Path, help="keep the run directory here")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.set_defaults(func=lambda args: print(json.dumps(
        run_bench(args.agents, args.duration, args.out))) or 0)
