"""A real ``wfdmpc run`` process: summary.json carries the provenance (version, git commit,
command line, UTC start/end, host, pid, heartbeat) and one status word, and the time series'
fixed-width run_status says the same — running while it runs, interrupted after Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import netCDF4

from wfdmpc import __version__
from wfdmpc.io.run_summary import displayed_status
from wfdmpc.io.timeseries import read_status

ROOT = Path(__file__).parents[2]


def _start(out: Path, duration_s: float, cache: Path) -> subprocess.Popen:
    env = {**os.environ, "WFDMPC_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "wfdmpc", "run", "wfsim-9turb", "--duration", str(duration_s),
         "--set", "plant.time.spinup_s=100.0", "--quiet", "--out", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # Ctrl-C as at a terminal, however the suite was started: a shell's background job
        # (`cmd &` without job control) inherits SIGINT ignored, and Python keeps it so
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_complete_run_records_provenance_and_status(tmp_path):
    out = tmp_path / "run"
    proc = _start(out, 30.0, tmp_path / "cache")
    try:
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    s = _summary(out)
    assert s["status"] == "complete" and displayed_status(s) == "complete"
    assert s["wfdmpc_version"] == __version__ and s["host"] == socket.gethostname()
    assert s["pid"] == proc.pid and "--out" in s["command_line"]
    assert s["started_utc"] <= s["ended_utc"] and s["ended_utc"].endswith("Z")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=False).stdout.strip()
    if head:
        assert s["git_commit"].startswith(head[:12])
    with netCDF4.Dataset(out / "timeseries.nc") as ds:
        assert read_status(ds) == "complete" and ds.dimensions["time"].size == 30


def test_ctrl_c_leaves_interrupted_in_both_files(tmp_path):
    out = tmp_path / "run"
    proc = _start(out, 2000.0, tmp_path / "cache")
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:  # until it records (a running summary with steps)
            try:
                s = _summary(out)
            except (OSError, json.JSONDecodeError):
                s = {}
            if s.get("status") == "running" and (s.get("steps") or 0) >= 25:
                break
            time.sleep(0.2)
        assert s.get("status") == "running" and s["pid"] == proc.pid
        assert displayed_status(s) == "running"  # its writer is alive
        with netCDF4.Dataset(out / "timeseries.nc") as ds:
            assert read_status(ds) == "running"
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    s = _summary(out)
    assert s["status"] == "interrupted" and s["ended_utc"] is not None
    assert 25 <= s["steps"] < 2000
    with netCDF4.Dataset(out / "timeseries.nc") as ds:
        assert read_status(ds) == "interrupted"
        assert ds.dimensions["time"].size == s["steps"]
    # a 'running' summary whose writer is gone reads as dead
    assert displayed_status({**s, "status": "running"}).startswith("running (dead")
