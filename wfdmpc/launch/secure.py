"""A deployment over mutual TLS with the router's per-role ACL (:mod:`wfdmpc.bus.security`).

::

    plan = secure_bus_plan(run_dir / "certs", farm="demo", n_agents=9)
    run_distributed(scenario, run_dir, farm="demo", bus_plan=plan)

Fresh certificates are made for the run (a new CA, the router's, one per role: ``plant``,
``reference``, ``aggregator``, ``launcher``, ``recorder``, ``agent-<i>``), the router is
``wfdmpc router --secure DIR`` (TLS only, mTLS, ACL), every role connects as a TLS client with
its own certificate (``--bus-config DIR/<cn>.bus.json``) and the launcher uses ``launcher``'s.
The ACL names the farm: pass the same ``farm`` to :func:`run_distributed`. The CA's private
key is discarded once the certificates are signed (nothing in ``cert_dir`` can mint a
certificate), and the router keeps every ACL denial in ``<run dir>/logs/acl-denials.jsonl``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from wfdmpc.bus.security import AgentHosts, gen_certs, role_bus_dict, role_cns, role_settings
from wfdmpc.bus.zconfig import LOOPBACK, free_loopback_port
from wfdmpc.launch.deployment import DeploymentBus

LAUNCHER_CN = "launcher"


def bus_config_path(cert_dir: str | Path, cn: str) -> Path:
    """The ``--bus-config`` file of the role with certificate ``cn``."""
    return Path(cert_dir) / f"{cn}.bus.json"


def _cn_of(role: str, n_agents: int, agent_hosts: AgentHosts | None = None) -> str:
    """Certificate CN of a launcher role name (``agent-3`` and its restarts ``agent-3-r1``,
    ``host-1``).

    Role names count turbines from 1 (WT3's agent is ``agent-3``); certificate CNs and the ACL
    use the bus index, from 0 (``agent-2``)."""
    if role.startswith("agent-"):
        number = role.removeprefix("agent-").split("-", 1)[0]
        cn = f"agent-{int(number) - 1}" if number.isdigit() else role
    else:  # the web monitor joins as 'monitor': subscribe only (no puts, no token)
        cn = role
    cns = role_cns(n_agents, agent_hosts)
    if cn not in cns:
        raise ValueError(f"role {role!r} has no certificate (allowed: {', '.join(cns[:12])}…)")
    return cn


def secure_bus_plan(cert_dir: str | Path, farm: str, n_agents: int, port: int | None = None,
                    host: str = LOOPBACK, extra_cns: Sequence[str] = (),
                    agent_hosts: AgentHosts | None = None) -> DeploymentBus:
    """Certificates in ``cert_dir`` and the :class:`DeploymentBus` of an mTLS + ACL run.

    ``port`` (None: a free loopback port) and ``host`` are where the router listens
    (``tls/<host>:<port>``; ``host`` is also the router certificate's SAN); ``extra_cns``
    get CA-signed certificates with no rights (a test's ``rogue``); ``agent_hosts`` (host id →
    turbines, :func:`wfdmpc.launch.plan.host_turbines` of the scenario) gives every agent host
    a certificate allowed exactly its own turbines' keys.
    """
    d = Path(cert_dir)
    gen_certs(d, farm, n_agents, hosts=(host,), extra_cns=tuple(extra_cns),
              agent_hosts=agent_hosts)
    port = free_loopback_port() if port is None else port
    endpoint = f"tls/{host}:{port}"
    for cn in (*role_cns(n_agents, agent_hosts), *extra_cns):  # gen-certs wrote the default port
        bus_config_path(d, cn).write_text(
            json.dumps(role_bus_dict(d, cn, (endpoint,)), indent=2) + "\n")

    def role_args(name: str) -> list[str]:
        return ["--bus-config", str(bus_config_path(d, _cn_of(name, n_agents, agent_hosts)))]

    return DeploymentBus(
        router_args=("router", "--listen", endpoint, "--secure", str(d)), port=port,
        connect=endpoint, launcher=role_settings(d, LAUNCHER_CN, (endpoint,)),
        role_args=role_args, acl=True)
