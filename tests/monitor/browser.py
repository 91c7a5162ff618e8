"""Real headless Chromium for the monitor's page tests (Debian's ``chromium``; CI installs it)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import pytest

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")
BROWSER_TIMEOUT_S = 300  # generous: a loaded 2-core machine starts chromium slowly


def chromium() -> str:
    """The chromium binary, or skip the test saying how to get it."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("no 'chromium' on PATH: the browser test needs Debian's chromium "
                    "(apt-get install chromium; .ci/run installs it)")
    return path


def _run(args: list[str]) -> subprocess.CompletedProcess:
    """Run chromium in its own session; its whole process tree is gone when this returns."""
    with tempfile.TemporaryDirectory(prefix="wfdmpc-chromium-") as profile:
        cmd = [chromium(), *FLAGS, f"--user-data-dir={profile}", *args]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            out, err = proc.communicate(timeout=BROWSER_TIMEOUT_S)
        finally:
            try:  # renderer and helper processes too, whatever happened
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
        return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def dump_dom(url: str, budget_ms: int = 10_000) -> str:
    """The page's DOM after ``budget_ms`` of (virtual) time: its scripts have run."""
    out = _run(["--dump-dom", f"--virtual-time-budget={budget_ms}", url])
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def screenshot(url: str, path: Path, size: str = "1300,1500", budget_ms: int = 10_000) -> Path:
    out = _run([f"--screenshot={path}", f"--window-size={size}",
                f"--virtual-time-budget={budget_ms}", url])
    assert out.returncode == 0 and Path(path).exists(), out.stderr[-2000:]
    return Path(path)
