"""``wfdmpc launch CONFIG.toml``: start a whole distributed deployment from one launch file."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wfdmpc.cli.monitor import add_monitor_arguments, monitor_plan
from wfdmpc.cli.run import add_out_arguments, distributed_sets
from wfdmpc.config import ScenarioError, with_overrides
from wfdmpc.io.rundir import prepare_run_dir
from wfdmpc.launch import run_distributed
from wfdmpc.launch.config import load_launch_config
from wfdmpc.launch.faults import FaultKind, parse_faults, parse_host_fault
from wfdmpc.launch.plan import agent_host_count
from wfdmpc.signals.preflight import check_before_start


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("launch", help="start a distributed deployment from a launch file "
                       "(see deploy/launch/)")
    p.add_argument("config", type=Path, help="launch TOML file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_out_arguments(p, "launch")
    add_monitor_arguments(p)
    p.add_argument("--agents-per-process", type=int, metavar="A",
                   help="turbine agents per OS process (overrides the launch file)")
    p.add_argument("--real-time", action="store_true", help="deployment (real-time) mode")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg, scenario = load_launch_config(args.config)
    sets = distributed_sets(args)
    scenario = with_overrides(scenario, sets) if sets else scenario
    try:
        faults = parse_faults(cfg.faults.kill, cfg.faults.freeze, cfg.faults.restart,
                              scenario.plant.turbines.count, scenario.run.duration_s)
        hosts = agent_host_count(scenario)
        host_flags: list[tuple[FaultKind, list[str]]] = [
            ("kill-host", list(cfg.faults.kill_host)),
            ("freeze-host", list(cfg.faults.freeze_host))]
        for kind, texts in host_flags:
            faults += [parse_host_fault(kind, t, hosts, scenario.run.duration_s) for t in texts]
        faults.sort()
    except ValueError as err:
        raise ScenarioError(f"{args.config}: faults: {err}") from None
    check_before_start(scenario)
    given = args.out if args.out is not None else (Path(cfg.out) if cfg.out else None)
    out = prepare_run_dir(given, force=args.force, name=f"{scenario.name}-launch")
    summary = run_distributed(scenario, out, progress=not args.quiet, faults=faults,
                              farm=cfg.farm, monitor=monitor_plan(args))
    print(json.dumps({k: summary.get(k) for k in (
        "status", "steps", "agent_processes", "admm_iterations_mean", "max_ct_gap_vs_centralized",
        "step_wall_s_median", "agents_dropped", "agents_rejoined", "agents_per_process",
        "startup_s")}, indent=2))
    return 0 if summary.get("status") == "complete" else 1
