"""The paper's 64 agents in 4 agent hosts, one per agent namespace, across the namespaces.

Plant + reference, aggregator and four agent "machines" (wfd-agents, wfd-agents1..3) reach each
other only through the router's bridge. Five steps of paper-9ms: the run completes, every step
is iterated to the tolerance and verified against the centralized QP. Bounded in time; skipped
where ``ip netns add`` is not permitted; the topology is gone afterwards, also on failure.
"""

from __future__ import annotations

import pytest
from deploy_runs import shared_cache

from deploy.netns import topology
from deploy.netns.deployment import run_netns_deployment
from wfdmpc.config import load_scenario, with_overrides

PERMITTED, WHY = topology.netns_permitted()
pytestmark = pytest.mark.skipif(not PERMITTED, reason=WHY)
STEPS = 5


def test_64_agents_in_4_hosts_over_4_namespaces(tmp_path_factory) -> None:
    out = tmp_path_factory.mktemp("netns-hosts") / "run"
    sc = with_overrides(load_scenario("paper-9ms"),
                        [f"run.duration_s={float(STEPS)}", "distributed.agents_per_process=16"])
    topology.down()
    with pytest.MonkeyPatch.context() as mp:  # the roles inherit the cache; restored after
        mp.setenv("WFDMPC_CACHE", str(shared_cache(tmp_path_factory)))
        try:
            summary = run_netns_deployment(sc, out, timeout_s=400.0,
                                           agent_namespaces=topology.AGENT_NAMESPACES)
        finally:
            topology.down()
    assert topology.existing_namespaces() == set()
    assert summary["status"] == "complete" and summary["steps"] == STEPS, summary["netns"]
    assert summary["agent_processes"] == 4 and summary["agents_per_process"] == 16
    assert summary["verified_steps"] == STEPS
    assert summary["admm_status_counts"] == {"optimal": STEPS}
    assert summary["max_ct_gap_vs_centralized"] <= 1e-3
    assert summary["ct_bound_violations"] == 0 and summary["ct_rate_violations"] == 0
    logs = {p.name for p in (out / "logs").glob("*.log")}
    for h, ns in enumerate(topology.AGENT_NAMESPACES):  # one host per agent machine
        assert f"{ns}.host-{h}.log" in logs, sorted(logs)
        assert (out / "roles" / f"host-{h}.json").exists()
