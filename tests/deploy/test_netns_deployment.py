"""The real roles across network namespaces: router, plant + reference, aggregator, agents.

wfsim-9turb for 10 steps with every role in its own "host" (only the bridge in ``wfd-router``
connects them): the run completes, every step is verified against the centralized QP, no
constraint is violated and the metrics are the centralized run's. Skipped where
``ip netns add`` is not permitted. The topology is gone afterwards, also on failure.
"""

from __future__ import annotations

import json

import pytest
from deploy_runs import run_dir_fixture

from deploy.netns import topology
from deploy.netns.deployment import PLACEMENT
from wfdmpc.closedloop import run_closed_loop

PERMITTED, WHY = topology.netns_permitted()
pytestmark = pytest.mark.skipif(not PERMITTED, reason=WHY)
STEPS = 10

run = run_dir_fixture(STEPS, impairment=None)


def test_run_across_namespaces_completes_verified_without_violations(run) -> None:
    sc, summary, out = run
    n = sc.plant.turbines.count
    assert topology.existing_namespaces() == set()  # torn down
    assert summary["status"] == "complete" and summary["steps"] == STEPS, summary["netns"]
    assert all(code == 0 for code in summary["netns"]["exit_codes"].values()), summary["netns"]
    assert summary["agent_processes"] == n
    assert summary["verified_steps"] == STEPS
    assert summary["admm_status_counts"] == {"optimal": STEPS}
    assert summary["max_ct_gap_vs_centralized"] <= 1e-3
    assert summary["max_rel_objective_gap"] <= 1e-4
    assert summary["ct_bound_violations"] == 0 and summary["ct_rate_violations"] == 0
    assert summary["steps_missed"] == 0 and summary["setpoints_clamped"] == 0
    # every role ran in its own host namespace and wrote its report to the shared run dir
    logs = {p.name for p in (out / "logs").glob("*.log")}
    for role in ("plant", "reference", "aggregator", *(f"agent-{i + 1}" for i in range(n))):
        assert f"{PLACEMENT[role.split('-')[0]]}.{role}.log" in logs, role
        assert (out / "roles" / f"{role}.json").exists(), role
    assert json.loads((out / "summary.json").read_text())["netns"]["endpoint"].startswith(
        f"tcp/{topology.ROUTER_IP}:")


def test_metrics_equal_a_centralized_run(run, tmp_path) -> None:
    sc, summary, _ = run
    cent = run_closed_loop(sc, tmp_path / "centralized", progress=False)
    for key in ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N"):
        assert summary[key] == pytest.approx(cent[key], rel=1e-2), key
