"""The soak: a seeded random fault plan that is consistent by construction, and a bounded real
run (9 agent processes, real Zenoh, 0.2 % link loss) that passes every rule of the soak."""

from __future__ import annotations

import itertools
import json

import pytest

from wfdmpc.cli import main
from wfdmpc.launch.faults import check_plan
from wfdmpc.launch.soak import SoakPlan, random_fault_plan


@pytest.mark.parametrize("seed", range(20))
def test_random_plans_are_consistent_and_inside_the_run(seed):
    plan = SoakPlan(seed=seed)
    faults = random_fault_plan(64, 3600.0, plan)
    check_plan(faults)  # restarts only of killed agents, no overlapping windows
    kills = [f for f in faults if f.kind == "kill"]
    restarts = {(f.turbine, f.at_s) for f in faults if f.kind == "restart"}
    assert len(restarts) == len(kills)  # every kill is followed by a restart
    assert all(f.end_s <= 3600.0 - plan.margin_s for f in faults)
    times = sorted({f.at_s for f in faults if f.kind != "restart"})
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert 0.75 * 60 <= min(gaps) and max(gaps) <= 1.25 * 60 + 1e-9  # an event every ~60 s
    per_event = {}
    for f in faults:
        if f.kind != "restart":
            per_event[f.at_s] = per_event.get(f.at_s, 0) + 1
    assert set(per_event.values()) <= {1, 2, 3}
    assert random_fault_plan(64, 3600.0, plan) == faults  # seeded


def test_bounded_soak_passes_every_rule(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "soak"
    code = main(["soak", "wfsim-9turb", "--duration", "90", "--every", "20", "--seed", "1",
                 "--set", "plant.time.spinup_s=150.0",
                 # paced: a restarted agent needs wall seconds to start on a loaded machine
                 "--set", "distributed.min_step_wall_s=0.3", "--out", str(out), "--quiet"])
    report = json.loads((out / "soak.json").read_text())
    printed = capsys.readouterr().out
    assert code == 0 and report["ok"], printed
    kinds = {f["kind"] for f in report["faults"]}
    assert kinds == {"kill", "restart", "freeze"}
    assert report["link_loss"] == 0.002
    rules = {v["rule"]: v for v in report["verdicts"]}
    assert rules["a frozen agent is not live while frozen"]["ok"]
    assert rules["every verified step within 0.001 of the centralized QP"]["ok"]
    assert report["summary"]["steps"] == 90 and report["summary"]["agents_dropped"] >= 2
    roles = json.loads((out / "roles" / "aggregator.json").read_text())
    assert roles["impairment_resent"] + sum(
        json.loads(p.read_text())["impairment_resent"] for p in (out / "roles").glob("agent-*")
    ) > 0  # the lossy link did lose (and resend) transmissions
    assert (out / "soak.png").stat().st_size > 10_000
