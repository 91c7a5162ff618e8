"""Shared fixtures. Every test leaves no process and no global state behind — enforced here.

``no_leftovers`` (autouse, per test) and ``no_leftovers_per_module`` (autouse, per test module,
which catches what module-scoped fixtures leave) fail when, after the test or the module:

- ``os.environ`` differs from what it was before (set with ``monkeypatch.setenv`` to have it
  restored), or
- a descendant of the pytest process that was not there before is still alive after a grace of
  ``GRACE_S`` seconds (roles, routers, workers: stop them in ``finally``).

Processes are read from ``/proc`` (the project runs on Linux). Zombies count as exited (the
process is gone, only its exit status waits to be collected), and so does the interpreter's own
``multiprocessing`` resource tracker, which lives as long as the interpreter once a ``spawn``
context has made a lock. Libraries that change the environment when first imported (netCDF4 sets
``HDF5_PLUGIN_PATH``) are imported here, before any snapshot.
"""

from __future__ import annotations

import multiprocessing.resource_tracker
import os
import time
from collections.abc import Iterator
from pathlib import Path

import netCDF4  # noqa: F401  (imported once here: it sets HDF5_PLUGIN_PATH in os.environ)
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

pytest_plugins = ["pytester"]  # tests/test_conftest_guard.py runs this conftest in a session

GRACE_S = 5.0  # time for processes that are exiting (a SIGTERMed role flushing its files)
_POLL_S = 0.05
_PYTEST_OWN = frozenset({"PYTEST_CURRENT_TEST"})  # pytest sets it to the running test's phase

ProcessId = tuple[int, int]  # (pid, start time in clock ticks): a reused pid is another process


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, parent pid, start time) of a process from /proc/PID/stat; None once it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    # the command name (field 2) sits in parentheses and may itself contain ') '
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1]), int(fields[19])


def _resource_tracker_pid() -> int | None:
    return getattr(multiprocessing.resource_tracker._resource_tracker, "_pid", None)


def live_descendants(root: int | None = None) -> dict[ProcessId, str]:
    """Every live (non-zombie) descendant of ``root`` (default: this process) → its command line.

    The interpreter's multiprocessing resource tracker is left out (see the module docstring).
    """
    root = os.getpid() if root is None else root
    children: dict[int, list[tuple[int, str, int]]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        stat = _stat(int(entry))
        if stat is not None:
            state, ppid, start = stat
            children.setdefault(ppid, []).append((int(entry), state, start))
    tracker = _resource_tracker_pid()
    found: dict[ProcessId, str] = {}
    todo = [root]
    while todo:
        for pid, state, start in children.get(todo.pop(), []):
            todo.append(pid)
            if state == "Z" or pid == tracker:
                continue
            found[(pid, start)] = _cmdline(pid)
    return found


def _cmdline(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return "?"
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()[:200]


def _still_alive(new: dict[ProcessId, str]) -> dict[ProcessId, str]:
    alive = {}
    for (pid, start), cmd in new.items():
        stat = _stat(pid)
        if stat is not None and stat[0] != "Z" and stat[2] == start:
            alive[(pid, start)] = cmd
    return alive


def leftovers(env_before: dict[str, str], procs_before: dict[ProcessId, str],
              grace_s: float = GRACE_S) -> list[str]:
    """What changed since the snapshot: one line per changed variable and per live new process.

    New processes get up to ``grace_s`` seconds to finish exiting before they count.
    """
    problems = []
    env_now = dict(os.environ)
    for name in sorted((env_before.keys() | env_now.keys()) - _PYTEST_OWN):
        before, now = env_before.get(name), env_now.get(name)
        if before != now:
            problems.append(f"environment variable {name}: {before!r} -> {now!r}")
    new = {k: v for k, v in live_descendants().items() if k not in procs_before}
    deadline = time.monotonic() + grace_s
    while new and time.monotonic() < deadline:
        time.sleep(_POLL_S)
        new = _still_alive(new)
    problems += [f"child process {pid} still running after {grace_s:g} s: {cmd}"
                 for (pid, _), cmd in sorted(new.items())]
    return problems


def _check(what: str) -> Iterator[None]:
    env_before, procs_before = dict(os.environ), live_descendants()
    yield
    problems = leftovers(env_before, procs_before)
    if problems:
        pytest.fail(f"{what} left global state behind:\n  " + "\n  ".join(problems),
                    pytrace=False)


@pytest.fixture(autouse=True)
def no_leftovers(request: pytest.FixtureRequest) -> Iterator[None]:
    """Fail the test if it leaves environment variables changed or child processes running."""
    yield from _check(f"test {request.node.nodeid}")


@pytest.fixture(scope="module", autouse=True)
def no_leftovers_per_module(request: pytest.FixtureRequest) -> Iterator[None]:
    """The same check around a whole module: what its module-scoped fixtures leave behind."""
    yield from _check(f"module {request.node.nodeid}")
