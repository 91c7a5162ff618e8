"""The role processes' environment: one BLAS thread each unless the user says otherwise."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from wfdmpc.bus.zconfig import free_loopback_port
from wfdmpc.launch.supervisor import SINGLE_THREADED_BLAS, ProcessGroup


def _environ(pid: int, timeout_s: float = 10.0) -> dict[str, str]:
    """The environment a live process was started with (Linux /proc)."""
    deadline = time.monotonic() + timeout_s
    while True:
        raw = Path(f"/proc/{pid}/environ").read_bytes()
        if raw or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    pairs = (item.split(b"=", 1) for item in raw.split(b"\0") if b"=" in item)
    return {k.decode(): v.decode() for k, v in pairs}


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs Linux /proc")
def test_a_role_gets_one_blas_thread_and_the_users_setting_wins(tmp_path, monkeypatch):
    for name in SINGLE_THREADED_BLAS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # the user's own choice for one of them
    with ProcessGroup(tmp_path / "logs", grace_s=2.0) as group:
        role = group.start("router", ["router", "--listen",
                                      f"tcp/127.0.0.1:{free_loopback_port()}"])
        env = _environ(role.pid)
        assert role.alive(), (tmp_path / "logs" / "router.log").read_text()
    assert env["OPENBLAS_NUM_THREADS"] == "1" and env["MKL_NUM_THREADS"] == "1"
    assert env["OMP_NUM_THREADS"] == "2"
    assert not role.alive()
