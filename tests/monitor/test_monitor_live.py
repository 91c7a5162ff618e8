"""The monitor on a real deployment (its own role process on the bus), its replay of the run
directory, and its page in a real headless browser."""

from __future__ import annotations

import contextlib
import io
import json
import re
import threading
import time
import urllib.request

import netCDF4
import numpy as np
import pytest
from browser import dump_dom, screenshot

from wfdmpc.bus.zconfig import free_loopback_port
from wfdmpc.config import load_scenario, with_overrides

STEPS = 24
KILL, FREEZE = 2, 6  # 0-based: kill WT3 at 6 s; freeze WT7 from 10 s for 4 s
STATE_KEYS = {"step", "time_s", "live_agents", "farm_power_W", "p_ref_W", "admm_iterations",
              "max_ct_gap_vs_centralized", "turbines"}


def _get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """A paced 9-turbine deployment with a kill and a freeze, watched through the monitor."""
    from wfdmpc.launch import MonitorPlan, run_distributed
    from wfdmpc.launch.faults import parse_faults

    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("monitor")
    mp.setenv("WFDMPC_CACHE", str(root / "cache"))
    sc = with_overrides(load_scenario("wfsim-9turb"), [
        f"run.duration_s={float(STEPS)}", "plant.time.spinup_s=150.0",
        # paced (a real-time deployment) so the poller sees every phase
        # one process per agent: the faults are signals and every agent writes its own log
        "distributed.real_time=true", "distributed.min_step_wall_s=0.4",
        "distributed.agents_per_process=1"])
    faults = parse_faults([f"{KILL + 1}@6"], [f"{FREEZE + 1}@10:4"], [], 9, float(STEPS))
    port = free_loopback_port()
    snaps: list[dict] = []
    done = threading.Event()

    def poll() -> None:
        while not done.is_set():
            try:
                snaps.append(_get_json(f"http://127.0.0.1:{port}/api/state"))
            except OSError:
                pass  # not up yet, or gone
            done.wait(0.2)

    poller = threading.Thread(target=poll, daemon=True)
    poller.start()
    said = io.StringIO()  # what the launcher shows a person (progress on, as the CLI does)
    try:
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            summary = run_distributed(sc, root / "run", progress=True, faults=faults,
                                      monitor=MonitorPlan(port))
    finally:
        done.set()
        poller.join(timeout=10)
        mp.undo()
    (root / "run" / "launcher-output.txt").write_text(said.getvalue())
    return summary, root / "run", [s for s in snaps if s["step"] is not None]


def test_live_state_follows_the_run_and_its_faults(live_run):
    summary, run_dir, snaps = live_run
    assert summary["status"] == "complete"
    assert snaps, "the monitor never answered /api/state during the run"
    assert all(set(s) == STATE_KEYS and len(s["turbines"]) == 9 for s in snaps)
    steps = [s["step"] for s in snaps]
    assert steps == sorted(steps) and max(steps) >= STEPS - 3 and len(set(steps)) >= 10
    before = [s for s in snaps if s["step"] < 6]
    assert before and all(s["live_agents"] == list(range(9)) for s in before)
    assert sum(s["p_ref_W"] is not None for s in snaps) >= 10
    after_kill = [s for s in snaps if 8 <= s["step"] < STEPS - 1]
    assert after_kill and all(KILL not in s["live_agents"] for s in after_kill)
    assert all(not s["turbines"][KILL]["alive"] for s in after_kill)
    frozen = [s for s in snaps if 11 <= s["step"] <= 13]
    assert frozen and all(FREEZE not in s["live_agents"] for s in frozen)

    # the numbers are the run's: P_ref equals the recorded reference at the same time, the gap
    # and the iteration counts are the aggregator's verification records
    with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
        t_s, p_ref = np.asarray(ds["time"][:]), np.asarray(ds["p_ref_W"][:])
    recs = [json.loads(x) for x in (run_dir / "verification.jsonl").read_text().splitlines()]
    gaps = {r["max_ct_gap"] for r in recs if r.get("verified")}
    iters = {r["iterations"] for r in recs}
    for s in snaps:
        if s["p_ref_W"] is not None and s["time_s"] > 0:  # the file starts at t = h
            k = int(np.argmin(np.abs(t_s - s["time_s"])))
            assert t_s[k] == s["time_s"] and s["p_ref_W"] == pytest.approx(p_ref[k], rel=1e-12)
        if s["max_ct_gap_vs_centralized"] is not None:
            assert s["max_ct_gap_vs_centralized"] in gaps  # (its size depends on the load)
        if s["admm_iterations"] is not None:
            assert s["admm_iterations"] in iters
        if any(t["power_W"] is None for t in s["turbines"]):  # joined mid-step: not yet known
            assert s["farm_power_W"] is None
        else:
            assert s["farm_power_W"] == pytest.approx(
                sum(t["power_W"] for t in s["turbines"]), rel=1e-9)
    assert sum(s["farm_power_W"] is not None for s in snaps) >= 10
    log = (run_dir / "logs" / "monitor.log").read_text()
    assert "serving http://127.0.0.1:" in log  # loopback only
    assert f"fault kill of WT{KILL + 1}'s agent" in log  # FAULT_EVENTs came over the bus
    assert f"fault freeze of WT{FREEZE + 1}'s agent" in log
    assert f"fault thaw of WT{FREEZE + 1}'s agent" in log
    rates = [float(x) for x in re.findall(r"agents live, (\d+) bus messages/s", log)]
    assert rates and max(rates) > 20  # every ADMM iterate and broadcast passes the monitor


@pytest.fixture(scope="module")
def replay_server(live_run):
    from wfdmpc.monitor.replay import RunFiles, layout_of, replay
    from wfdmpc.monitor.server import MonitorServer
    from wfdmpc.monitor.state import MonitorState

    run_dir = live_run[1]
    files = RunFiles(run_dir)
    state = MonitorState(layout_of(files.scenario))
    replay(files, state)
    server = MonitorServer(state, free_loopback_port(), mode="replay")
    server.start()
    try:
        yield server, run_dir
    finally:
        server.stop()


def test_replay_of_the_run_dir_ends_at_its_last_recorded_step(replay_server):
    server, run_dir = replay_server
    s = _get_json(server.url + "api/state")
    with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
        power = np.asarray(ds["power_W"][:])
        p_ref = np.asarray(ds["p_ref_W"][:])
    assert s["step"] == STEPS - 1 and s["time_s"] == float(STEPS)
    assert s["farm_power_W"] == pytest.approx(power[-1].sum(), rel=1e-12)
    assert s["p_ref_W"] == pytest.approx(p_ref[-1], rel=1e-12)
    assert [t["power_W"] for t in s["turbines"]] == pytest.approx(power[-1].tolist())
    last = [json.loads(x) for x in (run_dir / "verification.jsonl").read_text().splitlines()]
    last_verified = [r for r in last if r.get("verified")][-1]
    assert s["max_ct_gap_vs_centralized"] == last_verified["max_ct_gap"]
    assert KILL not in s["live_agents"]  # the aggregator dropped it and it never came back


@pytest.mark.timeout(900)  # chromium starts slowly on a loaded 2-core machine
def test_page_in_a_headless_browser_shows_the_step_and_every_turbine(replay_server, tmp_path):
    server, _ = replay_server
    with urllib.request.urlopen(server.url, timeout=10) as r:
        html = r.read().decode()
    # nothing from the internet: every script and link is served by the monitor itself
    for url in re.findall(r'(?:src|href)="([^"]+)"', html):
        assert url.startswith("/") or url.startswith("http://127.0.0.1:"), url
    dom = dump_dom(server.url)
    assert re.search(rf'id="step"[^>]*>{STEPS - 1}<', dom), "the page did not show the step"
    assert len(re.findall(r'class="turbine(?: down)?"', dom)) == 9
    assert len(re.findall(r'class="turbine down"', dom)) >= 1  # the killed agent
    assert 'data-bokeh="ready"' in dom, "BokehJS did not render the plots"
    shot = screenshot(server.url, tmp_path / "monitor.png")
    assert shot.stat().st_size > 20_000  # a rendered page, not a blank one


@pytest.mark.timeout(900)
def test_page_stays_readable_with_1024_turbines(tmp_path):
    """A 32 x 32 farm: every turbine gets its cell on the board and the map renders (one
    browser run; a screenshot of it is looked at by hand, see the test above for one)."""
    from wfdmpc.monitor.server import MonitorServer
    from wfdmpc.monitor.state import FarmLayout, MonitorState

    n = 1024
    gx, gy = np.meshgrid(np.arange(32) * 630.0, np.arange(32) * 380.0)
    state = MonitorState(FarmLayout(x_m=gx.ravel(), y_m=gy.ravel(), h_s=1.0, budget_s=1.0,
                                    name="grid-1024"))
    state.on_step(0, time.monotonic())
    rng = np.random.default_rng(3)
    for i in range(n):
        state.on_measurement(0, i, 3e6 + 1e6 * rng.random(), 4e5, 1.0 + rng.random())
    state.on_fault(0, 17, "kill")
    server = MonitorServer(state, free_loopback_port())
    server.start()
    try:
        dom = dump_dom(server.url)
        assert len(re.findall(r'class="turbine(?: down)?"', dom)) == n
        assert len(re.findall(r'class="turbine down"', dom)) == 1
        assert 'data-bokeh="ready"' in dom
    finally:
        server.stop()


def test_the_distributed_run_exports_the_qp_of_its_live_set(live_run, tmp_path, capsys):
    """``mpc export`` of a step after the kill: the rows are the live agents, and the
    centralized solve of that instance is the run's command within the verified gap."""
    from wfdmpc.api import solve_qp
    from wfdmpc.cli import main

    _, run_dir, _ = live_run
    step = 9
    out = tmp_path / "k.json"
    assert main(["mpc", "export", str(run_dir), "--step", str(step), "--out", str(out)]) == 0
    capsys.readouterr()
    rec = next(json.loads(x) for x in (run_dir / "qp_steps.jsonl").read_text().splitlines()
               if json.loads(x)["step"] == step)
    assert KILL not in rec["turbines"] and len(rec["turbines"]) == len(json.loads(
        out.read_text())["U"])
    sol = solve_qp(out)
    with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
        ct_run = np.asarray(ds["ct_command"][step])[rec["turbines"]]
    gap = next(json.loads(x)["max_ct_gap"] for x in (run_dir / "verification.jsonl")
               .read_text().splitlines() if json.loads(x)["step"] == step)
    assert np.max(np.abs(sol.ct[:, 0] - ct_run)) <= gap + 1e-6


def test_no_silent_stretches_spin_up_start_up_and_role_logs(live_run):
    _, run_dir, _ = live_run
    said = (run_dir / "launcher-output.txt").read_text()
    assert "wfsim-9turb spin-up" in said  # a fresh cache: the spin-up shows its progress
    assert "start-up: agents up 0/9" in said and "start-up: agents up 9/9" in said
    assert re.search(r"monitor: http://127\.0\.0\.1:\d+/", said)
    assert f"fault: step 6: kill WT{KILL + 1}'s agent" in said
    logs = run_dir / "logs"
    plant = (logs / "plant.log").read_text()
    assert "waiting for the launcher's START" in plant and f"stepping {STEPS} steps" in plant
    assert f"turbine {KILL}'s agent left: its setpoint is held" in plant
    agg = (logs / "aggregator.log").read_text()
    assert "ADMM over 9 agents" in agg and f"dropped turbine {KILL}'s agent" in agg
    assert f"dropped turbine {FREEZE}'s agent" in agg
    assert any("on the bus" in p.read_text() for p in logs.glob("agent-*.log"))
    assert "reference: on the bus" in (logs / "reference.log").read_text()
