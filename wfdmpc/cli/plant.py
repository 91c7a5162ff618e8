"""``wfdmpc plant simulate CASE --steps N --ct C[,C...] [--set K=V] [--json]``: open-loop run.

C'_T is applied directly (no lag, no spin-up) from a uniform start, so the run compares with
WFSim's open-loop case. CASE is a scenario file or a built-in name.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from tqdm import tqdm

from agents.plant_process import register_serve
from plant.openloop import simulate_open_loop
from wfdmpc.config import ScenarioError, load_scenario, with_overrides


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plant", help="run the wake-model plant on its own")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    s = actions.add_parser("simulate", help="open loop at fixed C'_T from a uniform start")
    s.add_argument("case", help="scenario TOML file or built-in scenario name")
    s.add_argument("--steps", type=int, required=True, help="number of steps of h")
    s.add_argument("--ct", required=True,
                   help="C'_T: one value for all turbines or one per turbine, comma-separated")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. plant.numerics.stress_stencil=wfsim")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=run_simulate)
    register_serve(actions)


def parse_ct(text: str, n_turbines: int) -> list[float]:
    """``"2"`` or ``"1,2,..."`` (one per turbine) → list of N finite values ≥ 0."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ScenarioError(
            f"--ct {text!r}: expected numbers, e.g. --ct 2.0 or --ct 1.5,2") from None
    if len(values) == 1:
        values = values * n_turbines
    if len(values) != n_turbines:
        raise ScenarioError(f"--ct: got {len(values)} values, expected 1 or {n_turbines} "
                            "(one per turbine)")
    bad = [v for v in values if not math.isfinite(v) or v < 0 or v > 10]
    if bad:
        raise ScenarioError(f"--ct: C'_T must be finite and in [0, 10]; got {bad}")
    return values


def run_simulate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.case)
    if args.set:
        scenario = with_overrides(scenario, args.set)
    if args.steps < 1:
        raise ScenarioError(f"--steps must be ≥ 1, got {args.steps}")
    config = scenario.plant
    ct = parse_ct(args.ct, config.turbines.count)
    if args.json:
        result = simulate_open_loop(config, ct, args.steps)
        result["scenario"] = scenario.name
        print(json.dumps(result))
        return 0
    with tqdm(total=args.steps, unit="step", file=sys.stderr) as bar:
        result = simulate_open_loop(config, ct, args.steps, on_step=lambda _m: bar.update())
    print(f"{scenario.name}: {result['steps']} steps to t = {result['time_s']:g} s, "
          f"{result['unknowns']} unknowns, {1e3 * result['wall_s_per_step']:.2f} ms/step")
    for i, (p, f, u, c) in enumerate(zip(result["power_W"], result["thrust_N"],
                                         result["U_disk_mps"], result["ct"], strict=True)):
        print(f"  WT{i + 1:<3d} C'_T {c:5.3f}  U_disk {u:6.3f} m/s  P {p / 1e6:7.3f} MW  "
              f"F {f / 1e3:8.1f} kN")
    print(f"  farm power {result['farm_power_W'] / 1e6:.3f} MW")
    return 0
