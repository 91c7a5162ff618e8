"""The namespace deployment over an impaired link: 20 ms delay and 5 % loss on every role.

This kernel has no ``sch_netem``, so the impairment is the transport's own
(:mod:`wfdmpc.bus.impairment`: a lost transmission is resent after 200 ms, in order, as TCP
does). The run must still complete with feasible commands (no constraint violated, no
setpoint missed); each ADMM iteration now costs at least one broadcast and one iterate hop,
so every step's ADMM wall time is bounded below by (iterations - 1) · 2 · delay — a lower
bound that fails if the impairment was not applied (clean iterations take ~5 ms).
"""

from __future__ import annotations

import json

import pytest
from deploy_runs import run_dir_fixture

from deploy.netns import topology
from wfdmpc.bus.impairment import Impairment

PERMITTED, WHY = topology.netns_permitted()
pytestmark = pytest.mark.skipif(not PERMITTED, reason=WHY)
STEPS = 4
IMPAIRMENT = Impairment(delay_ms=20.0, loss=0.05)

run = run_dir_fixture(STEPS, impairment=IMPAIRMENT)


def test_impaired_run_completes_without_violations(run) -> None:
    _, summary, _ = run
    assert summary["status"] == "complete" and summary["steps"] == STEPS, summary["netns"]
    assert summary["netns"]["impairment"]["loss"] == IMPAIRMENT.loss
    assert summary["verified_steps"] == STEPS
    assert summary["ct_bound_violations"] == 0 and summary["ct_rate_violations"] == 0
    assert summary["steps_missed"] == 0
    # Every step here ends at the ADMM wall cap (the link costs 40 ms a hop): the plant's setpoint
    # guard may clamp a cut step's setpoint. What it applies stays inside the limits (above), and
    # every clamp is one it counted as a bound or rate excess, or a command it brought back inside.
    assert summary["setpoints_clamped"] <= 2, summary["setpoints_clamped"]
    assert summary["setpoint_bound_violations"] + summary["setpoint_rate_violations"] \
        <= summary["setpoints_clamped"]


def test_every_admm_iteration_paid_the_link_delay(run) -> None:
    _, _, out = run
    records = [json.loads(x) for x in (out / "verification.jsonl").read_text().splitlines()]
    assert sorted(r["step"] for r in records) == list(range(STEPS))
    hop_s = IMPAIRMENT.delay_ms / 1000.0
    for r in records:
        assert r["iterations"] >= 1
        assert r["admm_wall_s"] >= (r["iterations"] - 1) * 2 * hop_s, r
