"""``wfdmpc bench plant --json``: wall time per plant step and peak memory, per case.

Each case runs in its own subprocess (``python -m wfdmpc.bench.plant --child CASE ...``) so that
its peak RSS is its own. A case runs open loop at C'_T = 2 from a uniform start: a short warm-up
(JIT, factorisation, first transients), then timed steps.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

from plant.farm import WindFarm
from wfdmpc.config import load_scenario

DEFAULT_CASES = ("wfsim-9turb", "paper-9ms")


def measure_case(name: str, steps: int, warmup: int) -> dict:
    """Median wall time of ``steps`` steps after ``warmup`` steps, and this process's peak RSS."""
    farm = WindFarm(load_scenario(name).plant, lag=False)
    for _ in range(warmup):
        farm.step_ct(2.0)
    walls = []
    for _ in range(steps):
        t0 = time.perf_counter()
        farm.step_ct(2.0)
        walls.append(time.perf_counter() - t0)
    peak_MB = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
    return {"name": name, "unknowns": farm.unknowns,
            "wall_s_per_step_median": float(np.median(walls)),
            "wall_s_per_step_max": float(np.max(walls)), "steps": steps, "warmup": warmup,
            "peak_rss_MB": round(peak_MB, 1)}


def run_cases(cases: tuple[str, ...], steps: int, warmup: int) -> dict:
    out = []
    for name in cases:
        proc = subprocess.run(
            [sys.executable, "-m", "wfdmpc.bench.plant", "--child", name, "--steps", str(steps),
             "--warmup", str(warmup)], capture_output=True, text=True, timeout=600, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"benchmark of {name} failed:\n{proc.stderr}")
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return {"cases": out}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plant", help="wall time per plant step and peak RSS per case")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--cases", default=",".join(DEFAULT_CASES), help="comma-separated scenarios")
    p.add_argument("--steps", type=int, default=30, help="timed steps per case")
    p.add_argument("--warmup", type=int, default=5, help="untimed steps first")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cases = tuple(c for c in args.cases.split(",") if c)
    print(json.dumps(run_cases(cases, args.steps, args.warmup)))
    return 0


def _child(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="wfdmpc.bench.plant")
    parser.add_argument("--child", required=True)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=5)
    args = parser.parse_args(argv)
    print(json.dumps(measure_case(args.child, args.steps, args.warmup)))
    return 0


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1:]))
