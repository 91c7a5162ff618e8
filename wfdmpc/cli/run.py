"""``wfdmpc run [SCENARIO] [--mode …] [--duration S] [--set KEY=VALUE …] --out DIR``."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from wfdmpc.cli.monitor import add_monitor_arguments, monitor_plan
from wfdmpc.config import DEFAULT_SCENARIO, Scenario, ScenarioError, load_scenario, with_overrides
from wfdmpc.io.run_summary import HEADLINE_KEYS
from wfdmpc.io.rundir import prepare_run_dir
from wfdmpc.launch import run_distributed
from wfdmpc.launch.faults import TURBINE_HELP, FaultKind, parse_faults, parse_host_fault
from wfdmpc.launch.plan import agent_host_count
from wfdmpc.signals.preflight import check_before_start

RUN_MODES = ("centralized", "proportional", "distributed")


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """SCENARIO, --duration and --set, shared by every command that runs a scenario."""
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"built-in name or TOML file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--duration", type=float, metavar="S",
                   help="controlled window in simulated seconds (default: the scenario's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set w=1e3 --set s=0.5 "
                        "--set plant.site.u_inf=12")


def add_distributed_arguments(p: argparse.ArgumentParser) -> None:
    """--agents-per-process and --real-time (distributed runs), shared by run/compare/sweep."""
    g = p.add_argument_group("distributed mode")
    g.add_argument("--agents-per-process", type=int, metavar="A",
                   help="turbine agents per OS process (1 = one process per turbine; default: "
                        "the scenario's distributed.agents_per_process, 0 = one host per core)")
    g.add_argument("--real-time", action="store_true",
                   help="deployment mode: ADMM wall-time cap, plant step timeout and pacing "
                        "(default: simulation, every step iterated to the tolerance)")


def distributed_sets(args: argparse.Namespace) -> list[str]:
    """The scenario overrides the distributed flags stand for."""
    sets = []
    if getattr(args, "agents_per_process", None) is not None:
        sets.append(f"distributed.agents_per_process={int(args.agents_per_process)}")
    if getattr(args, "real_time", False):
        sets.append("distributed.real_time=true")
    return sets


def scenario_from_args(args: argparse.Namespace, mode: str | None = None) -> Scenario:
    scenario = load_scenario(args.scenario)
    sets = [*args.set, *distributed_sets(args)]
    if args.duration is not None:
        sets.append(f"run.duration_s={float(args.duration)!r}")
    if mode is not None:
        sets.append(f'control.mode="{mode}"')
    return with_overrides(scenario, sets) if sets else scenario


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run the closed loop on a scenario and write its results")
    add_scenario_arguments(p)
    p.add_argument("--mode", choices=RUN_MODES, help="default: the scenario's control.mode")
    add_out_arguments(p, "SCENARIO-MODE")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_distributed_arguments(p)
    add_fault_arguments(p)
    add_monitor_arguments(p)
    p.set_defaults(func=run)


def add_out_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """--out and --force, shared by run, compare and launch (see :mod:`wfdmpc.io.rundir`)."""
    p.add_argument("--out", type=Path, metavar="DIR",
                   help=f"results directory; refused if it holds results, unless --force "
                   f"(default: a new runs/{what}-<UTC time>, with runs/latest pointing at it)")
    p.add_argument("--force", action="store_true",
                   help="let --out DIR replace the results and report of an earlier run there")


def add_fault_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "fault injection (distributed mode; times in simulated s)",
        f"{TURBINE_HELP}. The plan is checked as a whole: a restart needs an earlier kill of "
        "the same agent, freezes must not overlap a kill or another freeze of that agent, "
        "every time lies inside the run.")
    g.add_argument("--kill-agent", action="append", default=[], metavar="TURBINE@TIME",
                   help="SIGKILL turbine's agent at TIME, e.g. 12@120 (WT12)")
    g.add_argument("--freeze-agent", action="append", default=[], metavar="TURBINE@TIME:DUR",
                   help="SIGSTOP turbine's agent at TIME for DUR seconds, e.g. 5@300:30")
    g.add_argument("--restart-agent", action="append", default=[], metavar="TURBINE@TIME",
                   help="start a killed agent again at TIME, e.g. 12@400")
    g.add_argument("--kill-host", action="append", default=[], metavar="HOST@TIME",
                   help="SIGKILL agent host HOST (0-based; every agent it holds) at TIME")
    g.add_argument("--freeze-host", action="append", default=[], metavar="HOST@TIME:DUR",
                   help="SIGSTOP agent host HOST at TIME for DUR seconds")
    # a value such as "-1@5" is a (bad) fault spec for our parser to name, not an option
    p._negative_number_matcher = re.compile(r"^-\d")


def faults_from_args(args: argparse.Namespace, scenario: Scenario) -> list:
    try:
        faults = parse_faults(args.kill_agent, args.freeze_agent, args.restart_agent,
                              scenario.plant.turbines.count, scenario.run.duration_s)
        hosts = agent_host_count(scenario)
        host_flags: list[tuple[FaultKind, list[str]]] = [("kill-host", args.kill_host),
                                                         ("freeze-host", args.freeze_host)]
        for kind, texts in host_flags:
            faults += [parse_host_fault(kind, t, hosts, scenario.run.duration_s) for t in texts]
    except ValueError as err:
        raise ScenarioError(str(err)) from None
    return sorted(faults)


def run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args, args.mode)
    mode = scenario.control.mode
    faults = faults_from_args(args, scenario)
    if faults and mode != "distributed":
        raise ScenarioError("--kill-agent/--freeze-agent/--restart-agent need "
                            "--mode distributed (there are no agents to fault otherwise)")
    check_before_start(scenario)
    out = prepare_run_dir(args.out, force=args.force, name=f"{scenario.name}-{mode}")
    if mode == "distributed":
        summary = run_distributed(scenario, out, progress=not (args.quiet or args.json),
                                  faults=faults, monitor=monitor_plan(args))
    else:
        if args.monitor is not None:
            raise ScenarioError("--monitor needs --mode distributed (the monitor watches a "
                                "deployment's bus; replay a finished run with 'wfdmpc monitor "
                                "RUN_DIR')")
        # imported here (start-up time): a distributed launcher never runs the loop in process
        from wfdmpc.closedloop import run_closed_loop

        summary = run_closed_loop(scenario, out, progress=not (args.quiet or args.json))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        width = max(len(k) for k in HEADLINE_KEYS)
        for key in HEADLINE_KEYS:
            if key in summary:
                value = summary[key]
                text = f"{value:.6g}" if isinstance(value, float) else str(value)
                print(f"{key:<{width}}  {text}")
        print(f"{'results':<{width}}  {out}/summary.json, {out}/timeseries.nc")
    return 0 if summary.get("status") == "complete" else 1
