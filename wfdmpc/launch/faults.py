"""Fault injection plans: which agent to kill, freeze or restart, at which simulated time.

Written ``TURBINE@TIME`` (``--kill-agent 12@120``, ``--restart-agent 12@400``) and
``TURBINE@TIME:DURATION`` (``--freeze-agent 5@300:30``), times in simulated seconds from the
start of the controlled window, turbine indices 0-based.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

FaultKind = Literal["kill", "freeze", "restart", "kill-host", "freeze-host"]
_SPEC = re.compile(r"(?P<turbine>\d+)@(?P<at>\d+(?:\.\d*)?)(?::(?P<dur>\d+(?:\.\d*)?))?")


@dataclass(frozen=True, order=True)
class Fault:
    at_s: float
    kind: FaultKind
    turbine: int
    duration_s: float = 0.0
    host: int | None = None  # agent host of a "kill-host" / "freeze-host" (turbine = −1)


def parse_fault(kind: FaultKind, text: str, n_turbines: int, duration_s: float) -> Fault:
    """Parse one ``--KIND-agent`` value; errors name the flag and the allowed form and range."""
    flag = f"--{kind}-agent"
    m = _SPEC.fullmatch(text.strip())
    form = "TURBINE@TIME:DURATION" if kind == "freeze" else "TURBINE@TIME"
    if m is None or (kind == "freeze") != (m["dur"] is not None):
        raise ValueError(f"{flag} {text!r}: expected {form} (e.g. "
                         f"{'5@300:30' if kind == 'freeze' else '12@120'})")
    turbine, at = int(m["turbine"]), float(m["at"])
    if not 0 <= turbine < n_turbines:
        raise ValueError(f"{flag} {text!r}: turbine {turbine} out of range "
                         f"(allowed: 0..{n_turbines - 1})")
    if not 0 <= at < duration_s:
        raise ValueError(f"{flag} {text!r}: time {at} s outside the run (allowed: 0 ≤ t < "
                         f"{duration_s} s)")
    dur = float(m["dur"]) if m["dur"] is not None else 0.0
    if kind == "freeze" and dur <= 0:
        raise ValueError(f"{flag} {text!r}: duration must be > 0 s")
    return Fault(at, kind, turbine, dur)


def parse_faults(kills: list[str], freezes: list[str], restarts: list[str], n_turbines: int,
                 duration_s: float) -> list[Fault]:
    faults = [parse_fault("kill", t, n_turbines, duration_s) for t in kills]
    faults += [parse_fault("freeze", t, n_turbines, duration_s) for t in freezes]
    faults += [parse_fault("restart", t, n_turbines, duration_s) for t in restarts]
    return sorted(faults)


def parse_host_fault(kind: FaultKind, text: str, n_hosts: int, duration_s: float) -> Fault:
    """Parse one ``--kill-host H@T`` / ``--freeze-host H@T:D`` value (hosts 0-based, in
    ``wfdmpc.launch.plan`` order); errors name the flag and the allowed form and range."""
    if kind not in ("kill-host", "freeze-host"):
        raise ValueError(f"host fault kind {kind!r} (allowed: kill-host, freeze-host)")
    flag, freeze = f"--{kind}", kind == "freeze-host"
    m = _SPEC.fullmatch(text.strip())
    form = "HOST@TIME:DURATION" if freeze else "HOST@TIME"
    if m is None or freeze != (m["dur"] is not None):
        raise ValueError(f"{flag} {text!r}: expected {form} (e.g. "
                         f"{'1@30:5' if freeze else '1@30'})")
    host, at = int(m["turbine"]), float(m["at"])
    if not 0 <= host < n_hosts:
        raise ValueError(f"{flag} {text!r}: host {host} out of range (allowed: "
                         f"0..{n_hosts - 1}; see distributed.agents_per_process)")
    if not 0 <= at < duration_s:
        raise ValueError(f"{flag} {text!r}: time {at} s outside the run (allowed: 0 ≤ t < "
                         f"{duration_s} s)")
    dur = float(m["dur"]) if m["dur"] is not None else 0.0
    if freeze and dur <= 0:
        raise ValueError(f"{flag} {text!r}: duration must be > 0 s")
    return Fault(at, kind, -1, dur, host=host)
