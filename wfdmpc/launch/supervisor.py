"""A group of role processes started from one place and never left behind.

Each role is a fresh interpreter (``python -m wfdmpc ROLE …``): no process inherits the
launcher's Zenoh state (docs/design.md §6: spawn, never fork after zenoh is imported). Every child
gets its own log file in the run directory and its own session id, so the whole group can be
signalled.
``ProcessGroup`` is a context manager: leaving it, normally, on an exception or on Ctrl-C,
terminates every child (SIGTERM, then SIGKILL after a grace period) and reaps it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from wfdmpc.bus.zconfig import LEAN_ZENOH_RUNTIME
from wfdmpc.io.lifeline import child_env

# One BLAS thread per role. Every role is one busy thread of its own on a machine with few cores;
# OpenBLAS's own threads only spin for the cores the other roles need. With them, the plant's
# and the reference's start-up (both synthesise the ambient field: a Cholesky factor per
# frequency) took 15–19 s instead of 1 s in about half of the 64-agent benches, and a 64-agent
# start-up 5–19 s; with one thread 3.9–4.2 s (measured side by side, docs/architecture.md). The
# user's own settings win.
SINGLE_THREADED_BLAS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                        "MKL_NUM_THREADS": "1"}


@dataclass
class RoleProcess:
    name: str  # e.g. "plant", "agent-7"
    popen: subprocess.Popen
    log_path: Path

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None


class ProcessGroup:
    """Start, watch and stop the role processes of one deployment."""

    def __init__(self, log_dir: Path, grace_s: float = 5.0) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.grace_s = grace_s
        self.roles: dict[str, RoleProcess] = {}

    def start(self, name: str, args: list[str], env: dict[str, str] | None = None,
              stdin_pipe: bool = False) -> RoleProcess:
        """Start ``python -m wfdmpc *args`` as role ``name``; output goes to ``logs/name.log``.

        The child dies with this process (:mod:`wfdmpc.io.lifeline`); with ``stdin_pipe``
        its stdin is a pipe for :meth:`send` (an agent host's commands; EOF = launcher gone).
        """
        if name in self.roles:
            raise ValueError(f"role '{name}' started twice")
        log_path = self.log_dir / f"{name}.log"
        log = open(log_path, "ab")

        # the user's own ZENOH_RUNTIME and BLAS threads win; otherwise the lean runtime (see
        # LEAN_ZENOH_RUNTIME) and one BLAS thread (SINGLE_THREADED_BLAS)
        # WFDMPC_DEBUG: a role's log keeps the traceback of any error (its stderr is the log)
        full_env = {"ZENOH_RUNTIME": LEAN_ZENOH_RUNTIME, **SINGLE_THREADED_BLAS,
                    "WFDMPC_DEBUG": "1", **os.environ,
                    "PYTHONUNBUFFERED": "1", **child_env(), **(env or {})}
        popen = subprocess.Popen(
            [sys.executable, "-m", "wfdmpc", *args], stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.PIPE if stdin_pipe else subprocess.DEVNULL, env=full_env,
            start_new_session=True, close_fds=True)
        log.close()
        role = RoleProcess(name, popen, log_path)
        self.roles[name] = role
        return role

    def crashed(self) -> list[RoleProcess]:
        """Roles that exited with a non-zero code."""
        return [r for r in self.roles.values()
                if r.popen.poll() is not None and r.popen.returncode != 0]

    def exited(self) -> list[RoleProcess]:
        return [r for r in self.roles.values() if r.popen.poll() is not None]

    def signal(self, name: str, sig: int) -> None:
        """Send ``sig`` to role ``name`` (fault injection: SIGKILL, SIGSTOP, SIGCONT)."""
        role = self.roles[name]
        if role.alive():
            os.kill(role.pid, sig)

    def send(self, name: str, line: str) -> bool:
        """Write one command line to role ``name``'s stdin pipe; False if it is gone."""
        role = self.roles[name]
        pipe = role.popen.stdin
        if pipe is None or not role.alive():
            return False
        try:
            pipe.write(line.encode() + b"\n")
            pipe.flush()
        except (BrokenPipeError, OSError):
            return False
        return True

    def forget(self, name: str) -> RoleProcess:
        """Drop a finished role from the table (so that it may be started again)."""
        role = self.roles.pop(name)
        if role.alive():
            raise RuntimeError(f"role '{name}' is still running")
        return role

    def wait(self, names: list[str], timeout_s: float) -> bool:
        """Wait until all ``names`` have exited; True if they did within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        for name in names:
            remaining = deadline - time.monotonic()
            try:
                self.roles[name].popen.wait(timeout=max(remaining, 0.0))
            except subprocess.TimeoutExpired:
                return False
        return True

    def stop_all(self) -> None:
        """SIGTERM every live child (and its session), then SIGKILL what is left; reap all."""
        live = [r for r in self.roles.values() if r.alive()]
        for r in self.roles.values():
            if r.popen.stdin is not None:
                try:
                    r.popen.stdin.close()  # a host reads EOF: the launcher is leaving
                except OSError:
                    pass
        for r in live:
            _signal_session(r.pid, signal.SIGCONT)  # a frozen child cannot handle SIGTERM
            _signal_session(r.pid, signal.SIGTERM)
        deadline = time.monotonic() + self.grace_s
        for r in live:
            try:
                r.popen.wait(timeout=max(deadline - time.monotonic(), 0.05))
            except subprocess.TimeoutExpired:
                _signal_session(r.pid, signal.SIGKILL)
        for r in self.roles.values():
            try:
                r.popen.wait(timeout=self.grace_s)
            except subprocess.TimeoutExpired:
                _signal_session(r.pid, signal.SIGKILL)
                r.popen.wait(timeout=self.grace_s)

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


def _signal_session(pid: int, sig: int) -> None:
    """Signal the child's whole session (it is its own group leader); ignore if already gone."""
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass
