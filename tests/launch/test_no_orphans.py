"""No orphans: SIGKILL of the launcher leaves no process of its deployment behind (real processes).

A real ``wfdmpc run … --mode distributed`` is started, killed with SIGKILL during start-up (its
roles still importing) or while stepping, and every process it had started — router, roles and
their own children (the verifier) — must be gone within 10 s: the launcher's liveliness token
is the first line, the parent-death signal the second (and the only one during start-up).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

GONE_WITHIN_S = 10.0


def _children(pid: int) -> dict[int, int]:
    """pid → ppid of every live process below ``pid`` (from /proc)."""
    table: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":
            table[int(entry.name)] = int(fields[1])
    below, frontier = {}, [pid]
    while frontier:
        parent = frontier.pop()
        for child, ppid in table.items():
            if ppid == parent and child not in below:
                below[child] = ppid
                frontier.append(child)
    return below


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl: Linux only")
@pytest.mark.parametrize("when", ["startup", "stepping"])
def test_sigkill_of_the_launcher_leaves_nothing(tmp_path, when):
    out = tmp_path / "run"
    env = {**os.environ, "WFDMPC_CACHE": str(tmp_path / "cache")}
    launcher = subprocess.Popen(
        [sys.executable, "-m", "wfdmpc", "run", "wfsim-9turb", "--mode", "distributed",
         "--duration", "400", "--set", "plant.time.spinup_s=150.0", "--quiet", "--out",
         str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen: dict[int, int] = {}
    try:
        if when == "startup":  # the roles exist but are still importing
            assert _wait(lambda: len(_children(launcher.pid)) >= 5, 120.0)
        else:  # the plant has begun writing its time series
            assert _wait(lambda: (out / "timeseries.nc").exists(), 240.0)
            time.sleep(1.0)
        seen = _children(launcher.pid)
        assert seen, "the launcher started no process"
        launcher.send_signal(signal.SIGKILL)
        launcher.wait(timeout=10)
        left = _wait(lambda: not any(_alive(p) for p in seen), GONE_WITHIN_S)
        assert left, f"still alive {GONE_WITHIN_S} s after the launcher's SIGKILL: " \
                     f"{[p for p in seen if _alive(p)]}"
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
        for pid in seen:  # never leave anything behind, whatever the outcome
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
