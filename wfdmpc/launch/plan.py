"""The roles of a deployment and their command lines: one builder for every launcher.

Both the local launcher (:mod:`wfdmpc.launch.deployment`) and the network-namespace deployment
(``deploy/netns/deployment.py``) start the same roles with the same options; they differ only
in how a process is started (a local child, or ``ip netns exec NS …``) and where it runs.

Agents are packed into *agent hosts* (``[distributed] agents_per_process``): turbines
``0..N-1`` in contiguous blocks, host ``H`` holding ``H·a .. min((H+1)·a, N) − 1``. With one
agent per process the role is ``agent-<i>`` (``wfdmpc agent --turbine i``), as before; a host of
several is ``host-<H>`` (``wfdmpc agent --turbines LO-HI --host H --commands-stdin``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

from wfdmpc.config import Scenario, with_overrides
from wfdmpc.launch.role import agent_role_name

FIXED_ROLES = ("plant", "reference", "aggregator")


@dataclass(frozen=True)
class RoleSpec:
    """One process of a deployment: its name, kind, turbines and ``wfdmpc`` arguments."""

    name: str  # "plant", "agent-7", "host-1", a restart "agent-7-r1"
    kind: str  # "plant", "reference", "aggregator", "agent" or "host"
    argv: tuple[str, ...]  # after ``python -m wfdmpc``, before the common options
    turbines: tuple[int, ...] = ()
    commands_stdin: bool = False  # the launcher talks to it through a pipe (hosts)


def resolve_agents_per_process(value: int, n_turbines: int, cpus: int | None = None) -> int:
    """The packing in use: ``value`` if ≥ 1 (capped at N), else one host per CPU core.

    Why per core (measured on a 2-core machine, 64 agents, see docs/architecture.md): one
    process per agent spends the iteration waking 64 interpreters; one host leaves a core idle
    while the aggregator waits; one host per core keeps both busy.
    """
    if value < 0:
        raise ValueError(f"agents_per_process = {value} is out of range (allowed: ≥ 0)")
    if value >= 1:
        return min(value, n_turbines)
    cores = cpus if cpus is not None else (os.cpu_count() or 1)
    return max(1, math.ceil(n_turbines / max(cores, 1)))


def with_resolved_packing(scenario: Scenario, cpus: int | None = None) -> Scenario:
    """``scenario`` with ``agents_per_process`` resolved (0 → the count in use), so every role
    that reads the scenario file derives the same hosts, whatever machine it runs on."""
    d = scenario.distributed
    a = resolve_agents_per_process(d.agents_per_process, scenario.plant.turbines.count, cpus)
    if a == d.agents_per_process:
        return scenario
    return with_overrides(scenario, [f"distributed.agents_per_process={a}"])


def host_turbines(scenario: Scenario) -> dict[int, frozenset[int]]:
    """Agent host id → the turbines it may speak for (hosts of several agents only)."""
    n = scenario.plant.turbines.count
    a = resolve_agents_per_process(scenario.distributed.agents_per_process, n)
    if a == 1:
        return {}
    return {h: frozenset(g) for h, g in enumerate(agent_groups(n, a))}


def host_key_turbines(scenario: Scenario, key_of: Callable[[int], str]
                      ) -> dict[str, frozenset[int]]:
    """Per-host key (``key_of(host)``, e.g. ``FarmKeys.host_setpoints``) → the turbines a
    message on it may speak for (see :func:`speaks_for`)."""
    return {key_of(h): t for h, t in host_turbines(scenario).items()}


def speaks_for(host_keys: dict[str, frozenset[int]], key: str, turbine: int) -> bool:
    """May a row of ``turbine`` that came on ``key`` be taken? On an agent host's key
    (``host_keys``, :func:`host_key_turbines`) only for the host's own turbines: the router's
    ACL guards the key, not what the one message holds. On a turbine's own key, yes (the ACL
    and the endpoint's key check have seen to it)."""
    own = host_keys.get(key)
    return own is None or turbine in own


def agent_groups(n_turbines: int, agents_per_process: int) -> list[tuple[int, ...]]:
    """Turbines of each agent process, in host order (contiguous blocks)."""
    a = agents_per_process
    if a < 1:
        raise ValueError(f"agents_per_process = {a} is out of range (allowed: ≥ 1 once resolved)")
    return [tuple(range(lo, min(lo + a, n_turbines))) for lo in range(0, n_turbines, a)]


def agent_host_count(scenario: Scenario, cpus: int | None = None) -> int:
    """How many agent processes ``scenario``'s deployment starts (host ids 0..count−1)."""
    n = scenario.plant.turbines.count
    return len(agent_groups(n, resolve_agents_per_process(
        scenario.distributed.agents_per_process, n, cpus)))


def agent_role(turbine: int, restart: int = 0) -> RoleSpec:
    """A lone agent process (one per turbine, or a restart of a turbine whose host is gone)."""
    # role names and --turbine count from 1 (WT1 = 1), the bus index from 0
    return RoleSpec(agent_role_name(turbine, restart), "agent",
                    ("agent", "--turbine", str(turbine + 1)), (turbine,))


def host_role(host: int, turbines: tuple[int, ...], commands_stdin: bool = True) -> RoleSpec:
    """An agent host; ``commands_stdin``: the launcher holds a pipe to it (fault injection)."""
    lo, hi = turbines[0], turbines[-1]
    pipe = ("--commands-stdin",) if commands_stdin else ()
    return RoleSpec(f"host-{host}", "host",
                    ("agent", "--turbines", f"{lo + 1}-{hi + 1}", "--host", str(host), *pipe),
                    turbines, commands_stdin=commands_stdin)


def deployment_roles(scenario: Scenario, cpus: int | None = None,
                     commands_stdin: bool = True) -> list[RoleSpec]:
    """Every role of ``scenario``'s deployment, plant first, agents last (hosts get a command
    pipe unless ``commands_stdin`` is False: roles started where no launcher holds them)."""
    n = scenario.plant.turbines.count
    a = resolve_agents_per_process(scenario.distributed.agents_per_process, n, cpus)
    roles = [RoleSpec("plant", "plant", ("plant", "serve")),
             RoleSpec("reference", "reference", ("reference",)),
             RoleSpec("aggregator", "aggregator", ("aggregator",))]
    for h, group in enumerate(agent_groups(n, a)):
        roles.append(agent_role(group[0]) if a == 1 else host_role(h, group, commands_stdin))
    return roles


def common_role_args(scenario_path: str, connect: str, farm: str,
                     run_dir: str | None) -> list[str]:
    """The options every role gets: the scenario file, the router, the farm, the run dir."""
    out = ["--scenario", scenario_path, "--connect", connect, "--farm", farm]
    if run_dir is not None:
        out += ["--run-dir", run_dir]
    return [*out, "--follow-launcher"]


def needed_tokens(n_turbines: int) -> set[tuple[str, str]]:
    """(role, id) of every liveliness token a run needs before START (agents, not hosts)."""
    need = {("plant", "0"), ("reference", "0"), ("aggregator", "0")}
    return need | {("agent", str(i)) for i in range(n_turbines)}
