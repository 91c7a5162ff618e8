"""A real distributed deployment: router, plant, reference, aggregator and 9 agent processes.

The distributed answer must equal the centralized one step by step (verified by the aggregator),
the closed-loop metrics must match a centralized run of the same scenario, malformed messages put
on every key the roles listen to must be counted and dropped, and no process may be left behind.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from wfdmpc.closedloop import run_closed_loop
from wfdmpc.config import load_scenario, with_overrides

STEPS = 8


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from wfdmpc.launch import run_distributed

    base = tmp_path_factory.mktemp("dist")
    sc = with_overrides(load_scenario("wfsim-9turb"),
                        [f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=150.0",
                         "distributed.agents_per_process=1"])  # hosts: test_agent_hosts.py
    hostile: dict[str, int] = {}

    def inject(bus):
        keys = bus.keys
        targets = [keys.measurement(3), keys.setpoint(2), keys.reference(), keys.step_data(1),
                   keys.admm_iterate(5), keys.admm_broadcast(), keys.control()]
        for k, key in enumerate(targets):
            for payload in (b"", b"WFDM", b"\x00" * 40, os.urandom(200 + k)):
                bus.publish_bytes(key, payload)
                hostile[key] = hostile.get(key, 0) + 1

    with pytest.MonkeyPatch.context() as env:  # restored after the runs; the roles inherit it
        env.setenv("WFDMPC_CACHE", str(base / "cache"))
        dist = run_distributed(sc, base / "distributed", progress=False, on_start=inject)
        cent = run_closed_loop(sc, base / "centralized", progress=False)
    return sc, dist, cent, base, hostile


def test_run_completes_with_one_process_per_agent(runs):
    sc, dist, _, _, _ = runs
    assert dist["status"] == "complete" and dist["steps"] == STEPS
    assert dist["agent_processes"] == sc.plant.turbines.count
    assert dist["steps_missed"] == 0
    assert dist["ct_bound_violations"] == 0 and dist["ct_rate_violations"] == 0


def test_every_step_verified_against_centralized(runs):
    _, dist, _, base, _ = runs
    assert dist["verified_steps"] == STEPS
    assert dist["max_ct_gap_vs_centralized"] <= 1e-3
    assert dist["max_rel_objective_gap"] <= 1e-4
    records = [json.loads(x) for x in (base / "distributed" / "verification.jsonl")
               .read_text().splitlines()]
    assert sorted(r["step"] for r in records) == list(range(STEPS))
    assert all(r["status"] == "optimal" for r in records)


def test_closed_loop_metrics_match_centralized(runs):
    _, dist, cent, _, _ = runs
    for key in ("rms_tracking_error_W", "dF_N", "eF_N", "del_m4_N"):
        assert dist[key] == pytest.approx(cent[key], rel=1e-2), key


def test_hostile_messages_counted_and_dropped(runs):
    _, dist, _, base, hostile = runs
    roles = {p.stem: json.loads(p.read_text()) for p in (base / "distributed" / "roles").glob(
        "*.json")}
    # each role counted what reached its own subscriptions; the run went on (tests above)
    assert roles["agent-3"]["bad_messages_dropped"] >= 4  # its measurement key
    assert roles["plant"]["bad_messages_dropped"] >= 4  # setpoints
    assert roles["aggregator"]["bad_messages_dropped"] >= 4 * 3  # reference, step data, iterate
    assert dist["bad_messages_dropped"] >= sum(hostile.values())


def test_no_process_left_behind(runs):
    _, _, _, base, _ = runs
    for p in (base / "distributed" / "roles").glob("*.json"):
        pid = json.loads(p.read_text())["pid"]
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_time_series_readable(runs):
    import xarray as xr

    _, _, _, base, _ = runs
    with xr.open_dataset(base / "distributed" / "timeseries.nc") as ds:
        assert ds.sizes["time"] == STEPS
        assert np.all(np.isfinite(ds["power_W"].values))


def test_plant_records_the_reference_it_received(runs):
    """The plant records, beside each step's power, the reference the reference role published
    for that time (one step later on the bus, the last one after plant/end), not its own
    evaluation: equal to what the centralized loop records, and nothing recomputed."""
    import xarray as xr

    _, dist, _, base, _ = runs
    assert dist["reference_rows_recomputed"] == 0
    plant = json.loads((base / "distributed" / "roles" / "plant.json").read_text())
    reference = json.loads((base / "distributed" / "roles" / "reference.json").read_text())
    assert reference["published"] == STEPS + 1  # one per step and the end time's
    with xr.open_dataset(base / "distributed" / "timeseries.nc") as d, \
            xr.open_dataset(base / "centralized" / "timeseries.nc") as c:
        assert d.sizes["time"] == STEPS
        np.testing.assert_allclose(d["p_ref_W"].values, c["p_ref_W"].values, rtol=1e-12)
        np.testing.assert_allclose(d["f_Hz"].values, c["f_Hz"].values, rtol=1e-12)
    assert plant["bad_messages_dropped"] >= 4  # the hostile payloads on 'reference' reach it
