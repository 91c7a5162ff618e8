"""A real distributed run across the namespaces, with the real roles.

::

    wfd-router : wfdmpc router --listen tcp/10.77.0.1:7447
    wfd-plant  : wfdmpc plant serve, wfdmpc reference, the launcher session
    wfd-agg    : wfdmpc aggregator
    wfd-agents : wfdmpc agent --turbine 1 … N (WT1 = 1), or agent hosts over wfd-agents[1-3]

Each role is ``ip netns exec NS python -m wfdmpc ROLE --connect tcp/10.77.0.1:7447
--scenario DIR/scenario.toml --farm F --run-dir DIR --follow-launcher``; the only path
between the hosts is the bridge in ``wfd-router``. The launcher session
(:mod:`wfdmpc.launch.netns`, in ``wfd-plant``) waits for every token, publishes START and
leaves on the plant's STOP, and the roles leave with it. Logs go to ``DIR/logs/<ns>.<role>.log``,
results are merged into ``DIR/summary.json`` as by the local launcher.

Impairment: ``netem`` (a ``tc netem`` spec on every host's link, where the kernel has it) or
``impairment`` (the transport's own, :mod:`wfdmpc.bus.impairment`, given to every role
process through ``WFDMPC_LINK_IMPAIRMENT``: the substitute where there is no ``sch_netem``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from deploy.netns import hosts, topology
from deploy.netns.hosts import Command
from wfdmpc.bus.impairment import Impairment
from wfdmpc.bus.zconfig import LEAN_ZENOH_RUNTIME
from wfdmpc.closedloop.warmup import starting_state
from wfdmpc.config import Scenario, scenario_to_toml
from wfdmpc.io.lifeline import child_env
from wfdmpc.io.summary import write_json_atomic
from wfdmpc.launch.deployment import merge_results
from wfdmpc.launch.plan import common_role_args, deployment_roles, with_resolved_packing
from wfdmpc.launch.role import DEFAULT_FARM

REPO_ROOT = Path(__file__).resolve().parents[2]
ENDPOINT = f"tcp/{topology.ROUTER_IP}:{topology.ZENOH_PORT}"
PLACEMENT: dict[str, str] = {"router": topology.ROUTER_NS, "plant": "wfd-plant",
                             "reference": "wfd-plant", "launcher": "wfd-plant",
                             "aggregator": "wfd-agg", "agent": "wfd-agents",
                             "host": "wfd-agents"}
STARTUP_TIMEOUT_S = 180.0  # every role imports numpy/scipy/cvxpy on 2 shared cores
STEP_ALLOWANCE_S = 15.0  # run timeout per planned step (generous: only a hang should hit it)


def _env(impairment: Impairment | None) -> list[str]:
    """``env …`` prefix of a role's command: unbuffered logs, lean Zenoh runtimes, impairment,
    and the parent-death request (``ip netns exec`` and ``env`` exec in place, so the role's
    parent is this process, which starts the commands)."""
    pairs = {"PYTHONUNBUFFERED": "1",
             "ZENOH_RUNTIME": os.environ.get("ZENOH_RUNTIME", LEAN_ZENOH_RUNTIME),
             **child_env()}
    if impairment is not None:
        pairs.update(impairment.to_env())
    return ["env", *(f"{k}={v}" for k, v in pairs.items())]


def deployment_commands(scenario: Scenario, run_dir: Path, farm: str = DEFAULT_FARM,
                        impairment: Impairment | None = None, python: str = sys.executable,
                        run_timeout_s: float | None = None,
                        agent_namespaces: tuple[str, ...] = (PLACEMENT["agent"],)
                        ) -> list[Command]:
    """The commands of one run (router first, the launcher session last), see the module doc.

    The roles and their options are the local launcher's (:mod:`wfdmpc.launch.plan`); agent
    processes — lone agents or agent hosts — go to ``agent_namespaces`` in turn.
    """
    run_dir = Path(run_dir)
    common = common_role_args(str(run_dir / "scenario.toml"), ENDPOINT, farm, str(run_dir))
    env = _env(impairment)
    out = [Command(topology.ROUTER_NS, (*_env(None), python, "-m", "wfdmpc", "router",
                                        "--listen", ENDPOINT), "router", service=True,
                   ready="READY")]
    agent_k = 0
    for spec in deployment_roles(scenario, commands_stdin=False):
        if spec.turbines:
            netns = agent_namespaces[agent_k % len(agent_namespaces)]
            agent_k += 1
        else:
            netns = PLACEMENT[spec.kind]
        out.append(Command(netns, (*env, python, "-m", "wfdmpc", *spec.argv, *common),
                           spec.name))
    timeout = run_timeout_s or STEP_ALLOWANCE_S * scenario.controlled_steps
    out.append(Command(PLACEMENT["launcher"], (
        *_env(None), python, "-m", "wfdmpc.launch.netns", "--scenario",
        str(run_dir / "scenario.toml"), "--connect", ENDPOINT, "--farm", farm,
        "--startup-timeout", str(STARTUP_TIMEOUT_S), "--run-timeout", str(timeout)),
        "launcher"))
    return out


def _last_json(log: Path) -> dict[str, Any]:
    lines = log.read_text(errors="replace").strip().splitlines() if log.exists() else []
    for line in reversed(lines):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                break
    return {}


def run_netns_deployment(scenario: Scenario, out_dir: str | Path, *, farm: str = DEFAULT_FARM,
                         impairment: Impairment | None = None, netem: str | None = None,
                         timeout_s: float | None = None,
                         agent_namespaces: tuple[str, ...] = (PLACEMENT["agent"],)
                         ) -> dict[str, Any]:
    """Build the topology, run ``scenario`` across it, tear it down; the merged summary.

    ``timeout_s`` bounds the whole run (default: start-up allowance + 15 s per step); on
    expiry every process is stopped and the status says so. Needs root (see topology).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = with_resolved_packing(scenario)  # every namespace's roles derive the same hosts
    (out / "verification.jsonl").unlink(missing_ok=True)
    (out / "scenario.toml").write_text(scenario_to_toml(scenario))
    starting_state(scenario)  # fill the spin-up and warm-up caches before the roles read them
    run_s = STEP_ALLOWANCE_S * scenario.controlled_steps
    commands = deployment_commands(scenario, out, farm, impairment, run_timeout_s=run_s,
                                   agent_namespaces=agent_namespaces)
    wall0 = time.perf_counter()
    topology.up(netem)
    try:
        codes = hosts.run_hosts(commands, out / "logs",
                                timeout_s or STARTUP_TIMEOUT_S + run_s + 30.0, cwd=REPO_ROOT)
    finally:
        topology.down()
    wall_s = time.perf_counter() - wall0
    launcher = _last_json(out / "logs" / f"{PLACEMENT['launcher']}.launcher.log")
    status = launcher.get("status", "failed")
    summary = merge_results(out, scenario.plant.turbines.count, wall_s,
                            status if status in ("complete", "interrupted") else "failed")
    roles = deployment_roles(scenario, commands_stdin=False)
    summary["agent_processes"] = sum(1 for r in roles if r.turbines)
    summary["agents_per_process"] = max(len(r.turbines) for r in roles)
    summary["netns"] = {"exit_codes": codes, "launcher": launcher, "netem": netem,
                        "impairment": None if impairment is None else asdict(impairment),
                        "placement": PLACEMENT, "endpoint": ENDPOINT}
    write_json_atomic(out / "summary.json", summary)
    return summary
