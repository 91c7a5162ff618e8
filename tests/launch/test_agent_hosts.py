"""Agent hosts: 9 whole agents in 2 processes, faulted one by one and a whole host at once.

Turbines 0-4 live in host 0, 5-8 in host 1. Agent 2 is killed inside its host and restarted
there, agent 7 is frozen inside its host (its token stays: the aggregator's timeout catches
it), then host 1 is SIGKILLed: its agents drop together and the step in flight re-opens over
the live set. Every decided step must still be the centralized optimum of its live set.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from wfdmpc.bus.schema import HostStepData
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.faults import parse_faults, parse_host_fault
from wfdmpc.launch.plan import agent_groups, host_turbines

STEPS = 14


def test_host_packing_is_contiguous_and_complete():
    assert agent_groups(9, 5) == [(0, 1, 2, 3, 4), (5, 6, 7, 8)]
    assert agent_groups(64, 32) == [tuple(range(32)), tuple(range(32, 64))]
    sc = with_overrides(load_scenario("wfsim-9turb"), ["distributed.agents_per_process=4"])
    assert host_turbines(sc) == {0: frozenset(range(4)), 1: frozenset(range(4, 8)),
                                 2: frozenset({8})}
    with pytest.raises(ValueError, match="host 3 out of range"):
        parse_host_fault("kill-host", "3@1", 3, 10.0)


def test_agents_in_hosts_fault_alone_and_together(tmp_path, monkeypatch):
    from wfdmpc.launch import run_distributed

    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))  # the roles inherit it
    sc = with_overrides(load_scenario("wfsim-9turb"),
                        [f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=150.0",
                         "distributed.agents_per_process=5"])
    faults = sorted([*parse_faults(["3@2"], ["8@3:3"], ["3@5"], 9, float(STEPS)),  # WT3, WT8
                     parse_host_fault("kill-host", "1@9", 2, float(STEPS))])

    def inject(bus):  # host 0's key speaking for host 1's turbine 6 too (a compromised host)
        bus.publish(bus.keys.host_step_data(0), HostStepData(
            step=1, time_s=1.0, turbine=0, turbines=np.array([0.0, 6.0]),
            U_mps=np.array([8.0, 30.0]), ct_filtered=np.array([1.5, 1.5]),
            ct_prev=np.array([1.5, 1.5])))

    s = run_distributed(sc, tmp_path / "run", progress=False, faults=faults, on_start=inject)
    assert s["status"] == "complete" and s["steps"] == STEPS
    assert s["agent_processes"] == 2 and s["agents_per_process"] == 5
    assert s["ct_bound_violations"] == 0 and s["ct_rate_violations"] == 0
    assert s["drop_detection_s_max"] is not None and s["drop_detection_s_max"] <= 1.0
    agg = json.loads((tmp_path / "run" / "roles" / "aggregator.json").read_text())
    dropped = {d["turbine"] for d in agg["dropped"]}
    assert {2, 7, 5, 6, 8} <= dropped  # the killed, the frozen, and all of host 1
    # the row host 0 put for turbine 6 was dropped, its own row taken
    assert agg["messages_dropped_by_reason"]["step data not the host's own"] == 1
    assert 2 in {r["turbine"] for r in agg["rejoined"]}  # restarted inside its host
    assert s["rejoin_latency_steps_max"] <= 2
    recs = [json.loads(x) for x in (tmp_path / "run" / "verification.jsonl").read_text()
            .splitlines()]
    assert sorted(r["step"] for r in recs) == list(range(STEPS))
    assert all(r["status"] == "optimal" for r in recs)  # exact: no wall cap in simulation
    verified = [r for r in recs if r.get("verified")]
    assert len(verified) >= STEPS - 1
    assert max(r["max_ct_gap"] for r in verified) <= 1e-3
    late = [r for r in recs if r["step"] >= 11]
    assert late and all(r["live"] == 5 for r in late)  # host 0's five agents, 2 back among them
    host0 = json.loads((tmp_path / "run" / "roles" / "host-0.json").read_text())
    assert host0["agents"] == 5 and host0["broadcast_timing"]["broadcasts"] > 0
    # five roles (plant, reference, aggregator, two hosts): a peer mesh, each linked directly
    # to the four others and to the router it found them through
    for name in ("plant", "reference", "aggregator", "host-0"):  # (host 1 was killed)
        links = json.loads((tmp_path / "run" / "roles" / f"{name}.json").read_text())
        assert links["bus_links_peak"] == {"routers": 1, "peers": 4}, name
    assert s["iteration_breakdown_ms"]["total"] > 0
    parts = s["step_breakdown_ms"]  # the ADMM and the agents' step start happen inside control
    assert 0 < parts["admm"] < parts["control"] and 0 < parts["agents_step_start"]
    assert 0 < parts["aggregator_gather"] < parts["control"] and parts["plant_flow"] > 0
    phases = s["launch_phases_s"]  # the launcher's wall time, phase by phase, in order
    assert list(phases) == ["router", "roles", "first_step", "stepping", "shutdown", "merge"]
    assert all(v > 0 for v in phases.values())
    assert phases["roles"] == pytest.approx(s["startup_s"], abs=0.05)
    assert sum(phases.values()) - phases["merge"] == pytest.approx(s["wall_s"], abs=0.05)
    for p in (tmp_path / "run" / "roles").glob("*.json"):  # nothing left running
        with pytest.raises(ProcessLookupError):
            os.kill(json.loads(p.read_text())["pid"], 0)


def test_deadline_cuts_and_the_iteration_breakdown_add_up():
    from wfdmpc.launch.deployment import _deadline_cuts, iteration_breakdown_ms

    recs = [{"status": "optimal"}, {"status": "time_limit", "verified": True, "max_ct_gap": 2e-3},
            {"status": "time_limit", "verified": False}]
    assert _deadline_cuts(recs) == {"steps_cut_by_deadline": 2, "cut_steps_max_ct_gap": 2e-3}
    agg = {"iteration_timing": {"iterations": 10, "round_ms": 5.0, "aggregator_ms": 1.0}}
    procs = [{"broadcast_timing": {"busy_ms": 2.0, "wait_ms": 0.5}},
             {"broadcast_timing": {"busy_ms": 3.0, "wait_ms": 0.2}}]
    b = iteration_breakdown_ms(agg, procs)
    # the slowest process sets the agents' share; the round trip's rest is the bus
    assert b["agents"] == 3.0 and b["waiting"] == 0.2 and b["bus"] == pytest.approx(1.8)
    assert b["total"] == pytest.approx(6.0)  # = round trip + aggregator


def test_small_local_deployments_mesh_their_roles_as_peers_and_large_ones_go_through_the_router():
    from wfdmpc.launch.deployment import PEER_MESH_MAX_ROLES, DeploymentBus, bus_mesh

    assert DeploymentBus.loopback(mesh=True).role_args("host-0") == ["--bus-mode", "peer"]
    assert DeploymentBus.loopback(mesh=False).role_args("agent-1") == []
    assert bus_mesh(5) and bus_mesh(PEER_MESH_MAX_ROLES)  # two hosts; 13 lone agents
    assert not bus_mesh(PEER_MESH_MAX_ROLES + 1)  # 64 lone agents: 2000+ links
