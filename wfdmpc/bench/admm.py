"""``wfdmpc bench admm [--agents N] --json``: a real multi-process distributed run, measured.

It launches the whole deployment (router, plant, reference, aggregator, N agent processes) on
the paper's farm at 9 m/s — its first N turbines when N < 64 — runs a short controlled window
and reports the median wall time per control step, the ADMM iterations per step and the memory
per agent process, with the verification numbers beside them.

With ``--secure`` it runs the same scenario twice, plain (TCP router, no ACL) then secure
(:func:`wfdmpc.launch.secure.secure_bus_plan`: fresh certificates, mutual TLS, the topic table's
ACL, the router's denial log), reports both sets of figures and whether the two runs were equal
step for step: the same ADMM iterations and status wherever neither run hit its wall-time cap,
and the relative difference of the closed-loop metrics. On a loaded machine the 0.8 s ADMM wall
cap cuts steps short at different points in the two runs; ``--wall-cap S`` raises it (and the
agents' and the plant's timeouts with it) so that every step ends on its residuals.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from wfdmpc.config import Scenario, scenario_from_dict, with_overrides
from wfdmpc.config.argtypes import int_range, positive_float
from wfdmpc.config.builtin import builtin_scenario_dict
from wfdmpc.launch import run_distributed
from wfdmpc.launch.secure import secure_bus_plan


def bench_scenario(agents: int, duration_s: float) -> Scenario:
    data = builtin_scenario_dict("paper-9ms")
    t = data["plant"]["turbines"]
    if not 1 <= agents <= len(t["x"]):
        raise SystemExit(f"--agents {agents} is out of range (allowed: 1..{len(t['x'])})")
    t["x"], t["y"] = t["x"][:agents], t["y"][:agents]
    data["name"] = f"bench-admm-{agents}"
    data["run"] = {"duration_s": float(duration_s)}
    return scenario_from_dict(data, "benchmark scenario")


METRICS = ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N", "farm_power_mean_W")


def _figures(s: dict, wall: float) -> dict:
    return {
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


def run_bench(agents: int, duration_s: float, out: Path | None) -> dict:
    scenario = bench_scenario(agents, duration_s)
    with tempfile.TemporaryDirectory(prefix="wfdmpc-bench-admm-") as tmp:
        run_dir = out or Path(tmp) / "run"
        t0 = time.perf_counter()
        s = run_distributed(scenario, run_dir, progress=False)
        wall = time.perf_counter() - t0
    return {"agents": agents, **_figures(s, wall)}


def _records(run_dir: Path) -> dict[int, dict]:
    path = run_dir / "verification.jsonl"
    return {r["step"]: r for r in map(json.loads, path.read_text().splitlines())}


def run_bench_secure(agents: int, duration_s: float, out: Path | None,
                     wall_cap_s: float | None = None) -> dict:
    """Plain and secure runs of the same scenario, their figures and their step-by-step match."""
    scenario = bench_scenario(agents, duration_s)
    if wall_cap_s is not None:
        scenario = with_overrides(scenario, [
            f"distributed.admm.max_wall_s={wall_cap_s}",
            f"distributed.iteration_timeout_s={wall_cap_s}",
            f"distributed.step_timeout_s={4 * wall_cap_s}"])
    farm = "benchsecure"
    with tempfile.TemporaryDirectory(prefix="wfdmpc-bench-secure-") as tmp:
        base = out or Path(tmp)
        t0 = time.perf_counter()
        plain = run_distributed(scenario, base / "plain", progress=False, farm=farm)
        t1 = time.perf_counter()
        plan = secure_bus_plan(base / "certs", farm, agents)
        secure = run_distributed(scenario, base / "secure", progress=False, farm=farm,
                                 bus_plan=plan)
        t2 = time.perf_counter()
        a, b = _records(base / "plain"), _records(base / "secure")
    both = sorted(set(a) & set(b))
    uncapped = [k for k in both if a[k]["status"] == b[k]["status"] == "optimal"]
    equal = [k for k in uncapped if a[k]["iterations"] == b[k]["iterations"]]
    rel = {m: abs(secure[m] - plain[m]) / max(abs(plain[m]), 1e-300) for m in METRICS
           if plain.get(m) is not None and secure.get(m) is not None}
    worst = max(rel.values(), default=float("inf"))
    return {
        "agents": agents, "wall_cap_s": scenario.distributed.admm.max_wall_s,
        "plain": _figures(plain, t1 - t0),
        "secure": {**_figures(secure, t2 - t1), "acl_denials": secure.get("acl_denials")},
        "steps_compared": len(uncapped), "steps_equal": len(equal),
        "steps_capped": len(both) - len(uncapped), "metrics_rel_diff_max": worst,
        "equal_step_for_step": bool(both) and len(equal) == len(uncapped) == len(both)
        and worst <= 1e-6,
    }


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("admm", help="distributed run with N agent processes: step time, "
                       "iterations, memory")
    p.add_argument("--agents", type=int_range(1, 64), default=64,
                   help="number of agent processes (1..64)")
    p.add_argument("--duration", type=positive_float, default=60.0,
                   help="controlled window in simulated seconds (default 60)")
    p.add_argument("--out", type=Path, help="keep the run directory here")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--secure", action="store_true",
                   help="run plain and secure (mTLS + ACL) and compare them step for step")
    p.add_argument("--wall-cap", type=float, default=None, metavar="S",
                   help="with --secure: ADMM wall cap and timeouts (default: the scenario's)")
    p.set_defaults(func=lambda args: print(json.dumps(
        run_bench_secure(args.agents, args.duration, args.out, args.wall_cap) if args.secure
        else run_bench(args.agents, args.duration, args.out))) or 0)
