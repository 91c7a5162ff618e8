"""Run a deployment described by a *hosts file* across the namespaces, and collect the logs.

A hosts file is JSON: namespace → list of commands. A command is a string (split like a
shell would, no shell is run), an argv list, or an object::

    {"cmd": "...", "service": true, "ready": "READY", "name": "router"}

``service`` commands are stopped (SIGTERM, then SIGKILL) once every other command has ended;
with ``ready`` the runner waits for that text in the command's output before starting the
next command (e.g. a router before its clients). Placeholders ``{python}`` (this
interpreter), ``{router_ip}`` and ``{port}`` are substituted. Commands start in file order;
each one's stdout+stderr goes to ``<logs>/<netns>.<name>.log``.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from deploy.netns.topology import NAMESPACES, ROUTER_IP, ZENOH_PORT, netns_command

STOP_GRACE_S = 5.0


@dataclass(frozen=True)
class Command:
    """One process of the deployment."""

    netns: str
    argv: tuple[str, ...]
    name: str
    service: bool = False
    ready: str | None = None


def _substitute(text: str) -> str:
    return (text.replace("{python}", sys.executable).replace("{router_ip}", ROUTER_IP)
            .replace("{port}", str(ZENOH_PORT)))


def parse_hosts(data: dict[str, Any]) -> list[Command]:
    """Commands of a hosts mapping, validated (unknown namespaces/keys name the entry)."""
    if not isinstance(data, dict) or not data:
        raise ValueError("hosts: expected a non-empty JSON object namespace → commands")
    out: list[Command] = []
    names: set[str] = set()
    for netns, entries in data.items():
        if netns not in NAMESPACES:
            raise ValueError(f"hosts[{netns!r}]: unknown namespace (allowed: "
                             f"{', '.join(NAMESPACES)})")
        if not isinstance(entries, list):
            raise ValueError(f"hosts[{netns!r}]: expected a list of commands")
        for i, entry in enumerate(entries):
            where = f"hosts[{netns!r}][{i}]"
            spec = entry if isinstance(entry, dict) else {"cmd": entry}
            unknown = set(spec) - {"cmd", "service", "ready", "name"}
            if unknown:
                raise ValueError(f"{where}: unknown keys {sorted(unknown)} "
                                 "(allowed: cmd, service, ready, name)")
            cmd = spec.get("cmd")
            if isinstance(cmd, str):
                argv = shlex.split(_substitute(cmd))
            elif isinstance(cmd, list) and all(isinstance(a, str) for a in cmd):
                argv = [_substitute(a) for a in cmd]
            else:
                raise ValueError(f"{where}.cmd: expected a string or a list of strings")
            if not argv:
                raise ValueError(f"{where}.cmd: empty command")
            name = str(spec.get("name", f"{i}-{Path(argv[0]).name}"))
            if f"{netns}.{name}" in names:
                raise ValueError(f"{where}.name: {name!r} is used twice in {netns}")
            names.add(f"{netns}.{name}")
            out.append(Command(netns, tuple(argv), name, bool(spec.get("service", False)),
                               spec.get("ready")))
    return out


def load_hosts(path: str | Path) -> list[Command]:
    return parse_hosts(json.loads(Path(path).read_text()))


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM the command's own process group, SIGKILL it after STOP_GRACE_S."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=STOP_GRACE_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=STOP_GRACE_S)
    except ProcessLookupError:
        pass


def _wait_ready(cmd: Command, proc: subprocess.Popen[bytes], log: Path, deadline: float) -> None:
    while time.monotonic() < deadline:
        if cmd.ready in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            raise RuntimeError(f"{cmd.netns}.{cmd.name} exited ({proc.returncode}) before "
                               f"printing {cmd.ready!r}; see {log}")
        time.sleep(0.02)
    raise RuntimeError(f"{cmd.netns}.{cmd.name} did not print {cmd.ready!r} in time; see {log}")


def run_hosts(commands: list[Command], log_dir: str | Path, timeout_s: float,
              cwd: str | Path | None = None) -> dict[str, int | None]:
    """Start every command in its namespace; wait for the non-services (≤ ``timeout_s``);
    stop everything. Returns ``{"<netns>.<name>": returncode}`` (None: killed at timeout).
    Every process is stopped before this returns, also on errors."""
    logs = Path(log_dir)
    logs.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + timeout_s
    running: list[tuple[Command, subprocess.Popen[bytes]]] = []
    codes: dict[str, int | None] = {}
    try:
        for cmd in commands:
            log = logs / f"{cmd.netns}.{cmd.name}.log"
            with open(log, "wb") as f:
                proc = subprocess.Popen(netns_command(cmd.netns, list(cmd.argv)), stdout=f,
                                        stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        cwd=cwd, start_new_session=True)
            running.append((cmd, proc))
            if cmd.ready:
                _wait_ready(cmd, proc, log, deadline)
        for cmd, proc in running:
            if not cmd.service:
                try:
                    codes[f"{cmd.netns}.{cmd.name}"] = proc.wait(
                        timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    codes[f"{cmd.netns}.{cmd.name}"] = None
    finally:
        for cmd, proc in reversed(running):  # clients first, the router last
            _stop(proc)
            codes.setdefault(f"{cmd.netns}.{cmd.name}", proc.returncode)
    return codes
