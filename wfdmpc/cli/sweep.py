"""``wfdmpc sweep [SCENARIO …] [--mode …] [--duration S] [--set K=V …] --out DIR [--jobs J]``."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from wfdmpc.cli.run import add_distributed_arguments, distributed_sets, scenario_from_args

SWEEP_MODES = ("centralized", "distributed")


def register(sub: argparse._SubParsersAction) -> None:
    from wfdmpc.sweep import DEFAULT_SCENARIOS

    p = sub.add_parser(
        "sweep", help="run the paper's (w, s) grid on scenarios, in parallel and resumable",
        description="Runs w in {0, 1e2, 1e3, 1e4} at s = 1 and s in {1, 0.75, 0.5, 0.25, 0} at "
        "w = 1e3 (8 runs per scenario) into DIR/<scenario>/w<w>_s<s>/, and writes DIR/sweep.json. "
        "Runs already complete with the same scenario are not redone.")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help=f"built-in names or TOML files (default: {' '.join(DEFAULT_SCENARIOS)})")
    p.add_argument("--mode", choices=SWEEP_MODES, default="centralized",
                   help="farm controller of every run (default: centralized)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="controlled window in simulated seconds (default: the scenario's, 900)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every run (w and s are set by the sweep)")
    p.add_argument("--points", choices=("paper", "claims"), default="paper",
                   help="'paper': the 8-point grid; 'claims': only w = 0, (1e3, 1), (1e3, 0.75), "
                   "(1e3, 0.5), (1e4, 1), the points the paper's claims use (e.g. an ablation)")
    p.add_argument("--seeds", type=int, default=1, metavar="K",
                   help="also run the claim points with sweep seeds 1..K-1 (turbulence, "
                   "reference and sensor seeds + k) into DIR/<scenario>/seed<k>/ (default 1)")
    p.add_argument("--out", type=Path, required=True, help="sweep directory")
    p.add_argument("--jobs", type=int, metavar="J",
                   help=f"runs at once (default: the number of cores, {os.cpu_count()})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_distributed_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wfdmpc.sweep import DEFAULT_SCENARIOS, SweepError, paper_grid, plan_sweep, run_sweep
    from wfdmpc.sweep.grid import claim_grid

    if args.jobs is not None and args.jobs < 1:
        print(f"wfdmpc sweep: --jobs must be ≥ 1; got {args.jobs}", file=sys.stderr)
        return 2
    if args.seeds < 1:
        print(f"wfdmpc sweep: --seeds must be ≥ 1; got {args.seeds}", file=sys.stderr)
        return 2
    bases = [scenario_from_args(argparse.Namespace(scenario=name,
                                                   set=[*args.set, *distributed_sets(args)],
                                                   duration=args.duration), args.mode)
             for name in (args.scenarios or list(DEFAULT_SCENARIOS))]
    grid = claim_grid() if args.points == "claims" else paper_grid()
    runs = plan_sweep(bases, args.out, grid, seeds=args.seeds)
    meta = {"command": sweep_command(args), "scenarios": [b.name for b in bases],
            "mode": args.mode, "duration_s": bases[0].run.duration_s, "set": list(args.set),
            "points": args.points, "seeds": args.seeds}
    try:
        result = run_sweep(runs, args.out, jobs=args.jobs, progress=not args.quiet, meta=meta)
    except SweepError as err:
        print(f"wfdmpc sweep: {err}", file=sys.stderr)
        return 2
    print(f"runs: {len(result.ran)} run now, {len(result.skipped)} already complete, "
          f"{len(result.failed)} failed; {result.wall_s:.1f} s")
    for rel in result.failed:
        print(f"failed: {args.out / rel} (see its run.log)", file=sys.stderr)
    print(f"results: {args.out / 'sweep.json'}")
    return 1 if result.failed else 0


def sweep_command(args: argparse.Namespace) -> str:
    """The ``wfdmpc sweep`` command line that reproduces this sweep (for the results files)."""
    parts = ["wfdmpc", "sweep", *args.scenarios, "--mode", args.mode]
    if args.duration is not None:
        parts += ["--duration", f"{args.duration:g}"]
    for item in args.set:
        parts += ["--set", item]
    if getattr(args, "points", "paper") != "paper":
        parts += ["--points", args.points]
    if getattr(args, "seeds", 1) != 1:
        parts += ["--seeds", str(args.seeds)]
    if args.agents_per_process is not None:
        parts += ["--agents-per-process", str(args.agents_per_process)]
    if args.real_time:
        parts.append("--real-time")
    parts += ["--out", str(args.out)]
    return shlex.join(parts)
