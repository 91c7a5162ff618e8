"""Fault injection: plans parse strictly, and a real deployment survives killed/frozen agents."""

from __future__ import annotations

import json

import pytest

from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.faults import Fault, parse_faults


def test_fault_plans_parse_and_sort():
    f = parse_faults(["4@3"], ["7@2.5:2"], ["4@6"], n_turbines=9, duration_s=10)
    assert f == [Fault(2.5, "freeze", 7, 2.0), Fault(3.0, "kill", 4), Fault(6.0, "restart", 4)]


@pytest.mark.parametrize(("kills", "freezes", "needle"), [
    (["12"], [], "TURBINE@TIME"), (["9@1"], [], "out of range"), (["1@10"], [], "outside"),
    ([], ["1@2"], "TURBINE@TIME:DURATION"), (["1@2:3"], [], "TURBINE@TIME"),
])
def test_bad_fault_plans_are_refused(kills, freezes, needle):
    with pytest.raises(ValueError, match=needle):
        parse_faults(kills, freezes, [], n_turbines=9, duration_s=10)


def test_deployment_survives_killed_frozen_and_restarted_agents(tmp_path, monkeypatch):
    from wfdmpc.launch import run_distributed

    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))  # the roles inherit it
    steps = 60
    # one process per agent: the faults are real signals (hosts: test_agent_hosts.py); not
    # paced: the launcher holds the plant's clock until the restarted process has announced
    sc = with_overrides(load_scenario("wfsim-9turb"),
                        [f"run.duration_s={float(steps)}", "plant.time.spinup_s=150.0",
                         "distributed.agents_per_process=1"])
    faults = parse_faults(["4@2"], ["7@6:3"], ["4@4"], 9, float(steps))
    s = run_distributed(sc, tmp_path / "run", progress=False, faults=faults)
    assert s["status"] == "complete" and s["steps"] == steps
    assert s["ct_bound_violations"] == 0 and s["ct_rate_violations"] == 0
    assert s["setpoints_clamped"] <= 2  # at most a restarted agent's first command
    assert s["agents_dropped"] >= 2  # the killed one and the frozen one
    agg = json.loads((tmp_path / "run" / "roles" / "aggregator.json").read_text())
    assert 4 in {r["turbine"] for r in agg["rejoined"]}  # the restarted process took part
    # it rejoined at once in simulated time, however long its interpreter took to start
    assert s["rejoin_latency_steps_max"] <= 2
    assert 0 < s["rejoin_latency_s_max"] <= sc.distributed.startup_timeout_s
    assert s["drop_detection_s_max"] is not None and s["drop_detection_s_max"] <= 1.0
    assert s["steps_missed"] == 0  # no turbine in a step's live set went without its setpoint
    # every decided step was verified against the centralized QP over the same live set
    recs = [json.loads(x) for x in (tmp_path / "run" / "verification.jsonl").read_text()
            .splitlines()]
    verified = [r for r in recs if r.get("verified")]
    assert len(verified) >= steps - 2
    assert max(r["max_ct_gap"] for r in verified) <= 1e-3
    assert any(r["live"] < 9 for r in verified)  # some steps ran without the faulted agents
    assert max(r["live"] for r in recs if r["step"] > steps - 5) >= 8  # turbine 4 is back
