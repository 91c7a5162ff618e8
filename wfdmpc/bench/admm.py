"""``wfdmpc bench admm [--agents N] --json``: a real multi-process distributed run, measured.

It launches the whole deployment (router, plant, reference, aggregator, the agents packed into
hosts by ``--agents-per-process``) and runs a short controlled window: the paper's farm at
9 m/s (its first N turbines when N < 64), the built-in 16 × 16 farm for N = 256, and a
near-square grid at the paper's spacing for other sizes (1024 → 32 × 32: one farm, one ADMM of
1024 agents). It reports the median wall time per control step, the ADMM iterations per step,
where an iteration's time goes, start-up time and memory per agent, with the verification
numbers beside them. Simulation mode (every step to the tolerance) unless ``--real-time``.

With ``--secure`` it runs the same scenario twice, plain (TCP router, no ACL) then secure
(:func:`wfdmpc.launch.secure.secure_bus_plan`: fresh certificates — the agent hosts' too —,
mutual TLS, the topic table's ACL, the router's denial log), reports both sets of figures and
whether the two runs were equal step for step: the same ADMM iterations and status wherever
neither run hit its wall-time cap, and the relative difference of the closed-loop metrics.
With ``--real-time`` on a loaded machine the 0.8 s ADMM wall cap cuts steps short at different
points in the two runs; ``--wall-cap S`` raises it (and the agents' and the plant's timeouts
with it) so that every step ends on its residuals.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from wfdmpc.config import Scenario, scenario_from_dict, with_overrides
from wfdmpc.config.argtypes import int_range, positive_float
from wfdmpc.config.builtin import builtin_scenario_dict, grid_farm_dict
from wfdmpc.launch import run_distributed
from wfdmpc.launch.plan import host_turbines, with_resolved_packing
from wfdmpc.launch.secure import secure_bus_plan

MAX_AGENTS = 1024
# a short spin-up for the large grids (wakes need not have crossed a 20 km farm to time ADMM)
GRID_SPINUP_S = 300.0


def bench_farm_dict(agents: int) -> dict:
    """The farm of a benchmark with ``agents`` turbines (see the module doc)."""
    if not 1 <= agents <= MAX_AGENTS:
        raise SystemExit(f"--agents {agents} is out of range (allowed: 1..{MAX_AGENTS})")
    if agents <= 64:
        data = builtin_scenario_dict("paper-9ms")
        t = data["plant"]["turbines"]
        t["x"], t["y"] = t["x"][:agents], t["y"][:agents]
        return data
    if agents == 256:
        return builtin_scenario_dict("paper256-9ms")
    data = grid_farm_dict(agents)
    data["plant"]["time"]["spinup_s"] = GRID_SPINUP_S
    return data


def bench_scenario(agents: int, duration_s: float, agents_per_process: int = 0,
                   real_time: bool = False) -> Scenario:
    data = bench_farm_dict(agents)
    data["name"] = f"bench-admm-{agents}"
    data["run"] = {"duration_s": float(duration_s)}
    data["distributed"] = {"agents_per_process": agents_per_process, "real_time": real_time,
                           # a 1024-agent start-up on 2 shared cores needs more than 240 s
                           "startup_timeout_s": 600.0,
                           # a benchmark times the ADMM, not fault detection: on a loaded
                           # machine a host slow to answer must not be taken for a dead one
                           "iteration_timeout_s": 10.0}
    return scenario_from_dict(data, "benchmark scenario")


BENCH_KEYS = ("agent_processes", "agents_per_process", "steps", "verified_steps",
              "step_wall_s_median", "step_wall_s_max", "admm_status_counts",
              "max_ct_gap_vs_centralized", "max_rel_objective_gap", "startup_s",
              "iteration_breakdown_ms", "step_breakdown_ms", "rss_MB_per_agent", "pss_MB_per_agent",
              "steps_cut_by_deadline", "agents_dropped", "messages_total", "status")
METRICS = ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N", "farm_power_mean_W")


def _figures(s: dict, wall: float) -> dict:
    return {
        **{k: s.get(k) for k in BENCH_KEYS},
        "iterations_median": s.get("admm_iterations_median"),
        "iterations_mean": s.get("admm_iterations_mean"),
        "iterations_max": s.get("admm_iterations_max"),
        "admm_wall_s_median": s.get("admm_wall_s_median"),
        "wall_s_total": wall,
    }


def run_bench(agents: int, duration_s: float, out: Path | None, agents_per_process: int = 0,
              real_time: bool = False) -> dict:
    scenario = bench_scenario(agents, duration_s, agents_per_process, real_time)
    with tempfile.TemporaryDirectory(prefix="wfdmpc-bench-admm-") as tmp:
        run_dir = out or Path(tmp) / "run"
        t0 = time.perf_counter()
        s = run_distributed(scenario, run_dir, progress=False)
        wall = time.perf_counter() - t0
    return {"agents": agents, "real_time": real_time, **_figures(s, wall)}


def _records(run_dir: Path) -> dict[int, dict]:
    path = run_dir / "verification.jsonl"
    return {r["step"]: r for r in map(json.loads, path.read_text().splitlines())}


def run_bench_secure(agents: int, duration_s: float, out: Path | None,
                     wall_cap_s: float | None = None, agents_per_process: int = 0,
                     real_time: bool = False) -> dict:
    """Plain and secure runs of the same scenario, their figures and their step-by-step match."""
    scenario = with_resolved_packing(bench_scenario(agents, duration_s, agents_per_process,
                                                    real_time))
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
        hosts = {h: tuple(sorted(t)) for h, t in host_turbines(scenario).items()}
        plan = secure_bus_plan(base / "certs", farm, agents, agent_hosts=hosts)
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
        "agents": agents, "real_time": real_time,
        "wall_cap_s": scenario.distributed.admm.max_wall_s,
        "plain": _figures(plain, t1 - t0),
        "secure": {**_figures(secure, t2 - t1), "acl_denials": secure.get("acl_denials")},
        "steps_compared": len(uncapped), "steps_equal": len(equal),
        "steps_capped": len(both) - len(uncapped), "metrics_rel_diff_max": worst,
        "equal_step_for_step": bool(both) and len(equal) == len(uncapped) == len(both)
        and worst <= 1e-6,
    }


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("admm", help="distributed run with N agents: step time, iterations, "
                       "where an iteration's time goes, memory")
    p.add_argument("--agents", type=int_range(1, 1024), default=64,
                   help=f"number of turbine agents (1..{MAX_AGENTS}, default 64)")
    p.add_argument("--agents-per-process", type=int_range(0, 1024), default=0, metavar="A",
                   help="agents per OS process (1 = one process per agent; default 0 = one "
                        "host per CPU core)")
    p.add_argument("--real-time", action="store_true",
                   help="deployment mode: wall-time cap per step (steps cut are counted)")
    p.add_argument("--duration", type=positive_float, default=30.0,
                   help="controlled window in simulated seconds (default 30)")
    p.add_argument("--out", type=Path, help="keep the run directory here")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--secure", action="store_true",
                   help="run plain and secure (mTLS + ACL) and compare them step for step")
    p.add_argument("--wall-cap", type=float, default=None, metavar="S",
                   help="with --secure: ADMM wall cap and timeouts (default: the scenario's)")
    p.set_defaults(func=lambda args: print(json.dumps(
        run_bench_secure(args.agents, args.duration, args.out, args.wall_cap,
                         args.agents_per_process, args.real_time) if args.secure
        else run_bench(args.agents, args.duration, args.out, args.agents_per_process,
                       args.real_time))) or 0)
