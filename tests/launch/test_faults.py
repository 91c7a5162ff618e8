"""Fault injection: plans parse strictly, and a real deployment survives killed/frozen agents."""

from __future__ import annotations

import json

import pytest

from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.faults import Fault, parse_faults


def test_fault_plans_parse_and_sort_counting_turbines_from_1():
    f = parse_faults(["5@3"], ["8@2.5:2"], ["5@6"], n_turbines=9, duration_s=10)
    # WT5 is index 4, WT8 index 7
    assert f == [Fault(2.5, "freeze", 7, 2.0), Fault(3.0, "kill", 4), Fault(6.0, "restart", 4)]
    assert [x.number for x in f] == [8, 5, 5]
    assert parse_faults(["9@1"], [], [], 9, 10)[0].turbine == 8  # WT9 exists in a 9-turbine farm


@pytest.mark.parametrize(("kills", "freezes", "needle"), [
    (["12"], [], "TURBINE@TIME"), (["10@1"], [], r"no turbine 10 \(allowed: 1..9"),
    (["0@1"], [], r"no turbine 0 \(allowed: 1..9"), (["-1@5"], [], "no turbine -1"),
    (["1@10"], [], "outside"), (["1@-1"], [], "outside"),
    ([], ["1@2"], "TURBINE@TIME:DURATION"), (["1@2:3"], [], "TURBINE@TIME"),
    ([], ["1@8:3"], "ends at 11 s, after the run"),
])
def test_bad_fault_specs_are_refused(kills, freezes, needle):
    with pytest.raises(ValueError, match=needle):
        parse_faults(kills, freezes, [], n_turbines=9, duration_s=10)


@pytest.mark.parametrize(("kills", "freezes", "restarts", "needle"), [
    ([], [], ["3@5"], "agent 3 is not down at 5 s"),  # never killed
    (["3@5"], [], ["3@2"], "agent 3 is not down at 2 s"),  # restart before the kill
    (["3@5"], [], ["3@5"], "must come after"),
    (["3@2", "3@4"], [], [], "down since --kill-agent 3@2"),  # killed twice
    (["3@2"], ["3@4:1"], [], "down since"),  # frozen while dead
    (["3@4"], ["3@2:3"], [], "inside the freeze --freeze-agent 3@2:3"),  # kill while frozen
    ([], ["3@2:3", "3@4:1"], [], "inside the freeze"),  # overlapping freezes
    (["3@2"], [], ["3@4", "3@6"], "agent 3 is not down at 6 s"),  # restarted twice
])
def test_contradicting_fault_plans_are_refused(kills, freezes, restarts, needle):
    with pytest.raises(ValueError, match=needle):
        parse_faults(kills, freezes, restarts, n_turbines=9, duration_s=10)


def test_consistent_plans_are_accepted():
    # WT3: frozen, killed, restarted, killed, restarted; WT4: two freezes back to back
    f = parse_faults(["3@2", "3@6"], ["3@0:1", "4@5:1", "4@6:2"], ["3@4", "3@8"], 9, 10)
    assert len(f) == 7


def test_deployment_survives_killed_frozen_and_restarted_agents(tmp_path, monkeypatch):
    from wfdmpc.launch import run_distributed

    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))  # the roles inherit it
    steps = 60
    # one process per agent: the faults are real signals (hosts: test_agent_hosts.py); not
    # paced: the launcher holds the plant's clock until the restarted process has announced
    sc = with_overrides(load_scenario("wfsim-9turb"),
                        [f"run.duration_s={float(steps)}", "plant.time.spinup_s=150.0",
                         "distributed.agents_per_process=1"])
    faults = parse_faults(["5@2"], ["8@6:3"], ["5@4"], 9, float(steps))  # WT5 and WT8
    s = run_distributed(sc, tmp_path / "run", progress=False, faults=faults)
    assert s["status"] == "complete" and s["steps"] == steps
    assert s["ct_bound_violations"] == 0 and s["ct_rate_violations"] == 0
    assert s["setpoints_clamped"] <= 2  # at most a restarted agent's first command
    assert s["agents_dropped"] >= 2  # the killed one and the frozen one
    agg = json.loads((tmp_path / "run" / "roles" / "aggregator.json").read_text())
    assert 4 in {r["turbine"] for r in agg["rejoined"]}  # WT5 (index 4) took part again
    assert (tmp_path / "run" / "logs" / "agent-5-r1.log").exists()  # role names count from 1
    logged = [json.loads(x) for x in (tmp_path / "run" / "logs" / "faults.jsonl").read_text()
              .splitlines()]
    assert [(x["kind"], x["turbine"]) for x in logged] == [
        ("kill", 5), ("restart", 5), ("freeze", 8)]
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
