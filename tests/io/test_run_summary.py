"""The typed run summary: versioned, migrates old files, tells a dead 'running' run apart."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from datetime import UTC, datetime, timedelta

import pytest

from wfdmpc.cli.compare import DISTRIBUTED_ONLY, ROWS
from wfdmpc.io.run_summary import (
    HEADLINE_KEYS,
    SCHEMA_VERSION,
    RunSummary,
    displayed_status,
    read_summary,
    summary_from_dict,
    write_summary,
)
from wfdmpc.sweep.records import RECORD_KEYS

# a summary.json as the code before the typed model wrote it (schema version 1)
OLD_SUMMARY = {"scenario": "wfsim-9turb", "mode": "centralized", "turbines": 9,
               "steps_planned": 900, "h_s": 1.0, "w": 1000.0, "s": 0.5, "u_inf_ms": 8.0,
               "available_power_W": 3.4e7, "status": "incomplete", "steps": 75,
               "wall_s": 12.5, "rms_tracking_error_W": 1.2e5, "dF_N": 3.0e4,
               "ct_bound_violations": 0, "pjm_score": None}


def test_every_key_the_readers_name_is_a_field_of_the_model() -> None:
    fields = set(RunSummary.model_fields)
    named = {*HEADLINE_KEYS, *(r[0] for r in ROWS), *DISTRIBUTED_ONLY}
    named |= {k for k in RECORD_KEYS if k not in ("u_inf", "dF_norm", "eF_norm", "run_dir")}
    assert named <= fields, named - fields


def test_every_field_has_a_description() -> None:
    assert all(f.description for f in RunSummary.model_fields.values())


def test_an_old_summary_is_migrated(tmp_path) -> None:
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(OLD_SUMMARY))
    s = read_summary(tmp_path)
    assert s.schema_version == SCHEMA_VERSION
    assert s.status == "running" and s.u_inf_mps == 8.0 and s.steps == 75
    assert s.dF_N == 3.0e4 and s.pjm_score is None
    # written back, only what was there (plus the version) and under the new names
    write_summary(path, s)
    again = json.loads(path.read_text())
    assert again["u_inf_mps"] == 8.0 and "u_inf_ms" not in again
    assert set(again) == {*OLD_SUMMARY, "schema_version", "u_inf_mps"} - {"u_inf_ms"}


def test_bad_fields_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="status"):
        summary_from_dict({**OLD_SUMMARY, "status": "done"})
    with pytest.raises(ValueError, match="no_such_key"):
        summary_from_dict({**OLD_SUMMARY, "no_such_key": 1})
    with pytest.raises(ValueError, match="turbines"):
        summary_from_dict({**OLD_SUMMARY, "turbines": "nine"})


def test_a_running_summary_of_a_gone_process_reads_as_dead() -> None:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    host = socket.gethostname()
    dead = RunSummary(status="running", pid=child.pid, host=host)
    assert displayed_status(dead).startswith("running (dead: pid")
    alive = RunSummary(status="running", pid=os.getpid(), host=host)
    assert displayed_status(alive) == "running"
    assert displayed_status(RunSummary(status="complete", pid=child.pid, host=host)) == "complete"


def test_a_running_summary_from_another_host_is_judged_by_its_heartbeat() -> None:
    beat = datetime(2026, 1, 1, 12, 0, tzinfo=UTC)
    s = RunSummary(status="running", pid=1, host="elsewhere.invalid",
                   heartbeat_utc=beat.strftime("%Y-%m-%dT%H:%M:%S.000Z"))
    assert displayed_status(s, now_utc=beat + timedelta(seconds=60)) == "running"
    assert "dead" in displayed_status(s, now_utc=beat + timedelta(hours=1))
    assert "dead" in displayed_status(summary_from_dict(OLD_SUMMARY))  # no pid, no heartbeat
