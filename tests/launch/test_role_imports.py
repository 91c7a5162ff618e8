"""Start-up cost of a deployment: every role process imports what its own job needs, no more.

Five roles start at once on a 2-core machine; each used to import every subcommand (the closed
loop, the plant's solver, cvxpy, filterpy: about 1.2 s of CPU each). Each check runs a fresh
interpreter and reads its ``sys.modules``; on the code before the lazy dispatcher all of them
failed (``wfdmpc.cli`` imported every role and tool).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from wfdmpc.cli import COMMANDS, command_of

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("cvxpy", "plant.farm", "numba", "wfdmpc.closedloop.loop", "wfdmpc.launch.deployment")


def _modules_after(code: str, env: dict[str, str] | None = None) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    script = textwrap.dedent(code) + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=True, cwd=ROOT, env={**os.environ, **(env or {})})
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def _parsed(argv: list[str]) -> set[str]:
    """Modules after the dispatcher has parsed ``argv`` as ``python -m wfdmpc`` would (the
    role's own set-up not yet run)."""
    return _modules_after(f"""
        from wfdmpc.cli import build_parser, command_of
        argv = {argv!r}
        args = build_parser(command_of(argv)).parse_args(argv)
        assert args.func is not None
    """)


ROLE_ARGS = ["--scenario", "paper-9ms", "--connect", "tcp/127.0.0.1:7447"]


@pytest.mark.parametrize(("argv", "forbidden"), [
    (["router", "--listen", "tcp/127.0.0.1:7447"],
     (*HEAVY, "scipy", "filterpy", "agents", "wfdmpc.closedloop", "wfdmpc.bus.endpoint")),
    (["reference", *ROLE_ARGS],
     (*HEAVY, "filterpy", "scipy.signal", "scipy.stats", "clarabel", "wfdmpc.estimator",
      "wfdmpc.closedloop.warmup", "agents.agent_host")),
    (["agent", "--turbines", "0-31", "--host", "0", *ROLE_ARGS],
     (*HEAVY, "netCDF4", "agents.aggregator", "agents.plant_process")),
    # (the aggregator reads the filter's settings, for the plausibility window; not the filter)
    (["aggregator", *ROLE_ARGS],
     (*HEAVY, "filterpy", "wfdmpc.estimator.turbine", "scipy.interpolate", "agents.agent_host")),
    (["plant", "serve", *ROLE_ARGS, "--run-dir", "/tmp/unused"],
     ("cvxpy", "filterpy", "scipy.stats", "wfdmpc.estimator.turbine", "wfdmpc.control.mpc",
      "wfdmpc.closedloop.warmup_run", "wfdmpc.launch.deployment", "agents.agent_host",
      "agents.aggregator")),
    # the launcher of a distributed run, before its caches are checked: no plant, no loop
    (["run", "paper-9ms", "--mode", "distributed"],
     ("cvxpy", "filterpy", "plant.farm", "numba", "wfdmpc.closedloop.loop", "wfdmpc.control",
      "agents")),
], ids=["router", "reference", "agent-host", "aggregator", "plant", "launcher"])
def test_a_role_process_imports_only_its_own_code(argv: list[str], forbidden: tuple) -> None:
    loaded = _parsed(argv)
    assert not [m for m in forbidden if m in loaded]


@pytest.mark.parametrize("warmup_s", [10.0, 0.0])
def test_the_roles_set_up_from_the_caches_without_what_they_do_not_run(
        tmp_path: Path, warmup_s: float) -> None:
    """The reference role's own set-up: the available power from the launcher's warm-up cache
    (without a warm-up, as in the benches: from the spin-up file, with no farm built: it used
    to synthesise the ambient field beside the plant at every start-up) and the grid signals
    (the df/dt filter used to import scipy.signal, 0.5–1 s of CPU)."""
    scenario = ("from wfdmpc.config import load_scenario, with_overrides\n"
                "sc = with_overrides(load_scenario('wfsim-9turb'), ['plant.time.spinup_s=60.0',"
                f" 'run.warmup_s={warmup_s}', 'run.duration_s=5.0'])\n")
    env = {"WFDMPC_CACHE": str(tmp_path / "cache")}
    _modules_after(scenario + "from wfdmpc.closedloop.warmup import starting_state\n"
                   "starting_state(sc)\n", env)  # the launcher's part: fill the caches
    loaded = _modules_after(scenario + """
from agents.reference_role import start_available_power_W
from wfdmpc.signals import GridReference
available_W = start_available_power_W(sc)
assert available_W > 1e6
ref = GridReference.for_scenario(sc, available_W)
assert ref.horizon(0.0, 10, sc.plant.time.h).shape == (10,)
""", env)
    assert not [m for m in (*HEAVY, "scipy.signal", "filterpy", "wfdmpc.closedloop.warmup")
                if m in loaded]
    # the plant restores its farm from the same caches without the warm-up's MPC and filters
    loaded = _modules_after(scenario + """
from agents.plant_process import starting_state
start = starting_state(sc)
assert start.farm.time_s == 60.0 + sc.run.warmup_s
assert (start.observer_state is not None) == (sc.run.warmup_s > 0)
""", env)
    assert "plant.farm" in loaded
    assert not [m for m in ("cvxpy", "filterpy", "scipy.stats", "wfdmpc.closedloop.warmup_run",
                            "wfdmpc.control.observer") if m in loaded]


def test_the_dispatcher_picks_the_subcommand_only_when_that_changes_nothing() -> None:
    assert command_of(["agent", "--turbine", "3"]) == "agent"
    assert command_of(["--debug", "router"]) == "router"
    assert command_of(["--deb", "plant", "serve"]) == "plant"  # argparse's unique prefix
    # these need every subcommand: help, version, no command, an unknown one, "--"
    for argv in (["--help", "run"], ["-h"], ["--version", "run"], [], ["--debug"], ["nosuch"],
                 ["--", "run"], ["-x", "run"], ["ru"]):
        assert command_of(argv) is None, argv


def test_help_and_unknown_commands_still_list_every_subcommand() -> None:
    env = {**os.environ, "WFDMPC_DEBUG": "0"}
    helped = subprocess.run([sys.executable, "-m", "wfdmpc", "--help"], capture_output=True,
                            text=True, timeout=120, check=True, env=env)
    listed = helped.stdout.split("positional arguments:")[1].split("options:")[0]
    names = [line.split()[0] for line in listed.splitlines()
             if line.startswith("    ") and not line.startswith("     ")]
    assert names == list(COMMANDS)
    wrong = subprocess.run([sys.executable, "-m", "wfdmpc", "nosuch"], capture_output=True,
                           text=True, timeout=120, check=False, env=env)
    assert wrong.returncode == 2
    assert all(f"'{name}'" in wrong.stderr for name in COMMANDS), wrong.stderr
