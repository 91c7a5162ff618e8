"""What a sweep worker process does: spin a plant up, or run one run directory.

Workers are started with the ``spawn`` method and reused for many runs, so the heavy imports
(solvers, netCDF, numba kernels) are paid once per worker, not once per run. Everything a run
prints goes to its ``run.log``.
"""

from __future__ import annotations

import contextlib
import traceback
from pathlib import Path

from plant import cache_path
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.closedloop.warmup_cache import warmup_cache_path
from wfdmpc.config import load_scenario


def spin_up(scenario_path: str) -> str:
    """Spin the scenario's plant up and run its warm-up into the caches (no-op if cached); the
    path of the cache file the runs start from."""
    scenario = load_scenario(scenario_path)
    starting_state(scenario)
    if scenario.run.warmup_s > 0:
        return str(warmup_cache_path(scenario))
    return str(cache_path(scenario.plant))


def execute(scenario_path: str, run_dir: str, farm: str) -> str:
    """Run ``run_dir`` with the scenario in ``scenario_path``; the run's final status.

    ``farm`` names the bus prefix of a distributed run, distinct per run so that parallel
    deployments never hear each other.
    """
    scenario = load_scenario(scenario_path)
    out = Path(run_dir)
    with open(out / "run.log", "a") as log, contextlib.redirect_stdout(log), \
            contextlib.redirect_stderr(log):
        try:
            if scenario.control.mode == "distributed":
                from wfdmpc.launch import run_distributed

                summary = run_distributed(scenario, out, progress=False, farm=farm)
            else:
                from wfdmpc.closedloop import run_closed_loop

                summary = run_closed_loop(scenario, out, progress=False)
        except Exception:
            traceback.print_exc()
            raise
    return str(summary.get("status"))
