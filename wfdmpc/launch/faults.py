"""Fault injection plans: which agent to kill, freeze or restart, at which simulated time.

Written ``TURBINE@TIME`` (``--kill-agent 12@120``, ``--restart-agent 12@400``) and
``TURBINE@TIME:DURATION`` (``--freeze-agent 5@300:30``), times in simulated seconds from the
start of the controlled window. TURBINE is the turbine's number as the paper counts them,
WT1 = 1 (internally, :attr:`Fault.turbine` is the 0-based index).

A plan is checked as a whole (:func:`check_plan`) before anything starts: every fault inside the
run, a restart only of an agent that is down then, no kill or freeze of an agent that is already
down, and no two freeze windows (or a freeze and a kill) of the same agent that overlap.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from wfdmpc.config.base import UsageError

FaultKind = Literal["kill", "freeze", "restart", "kill-host", "freeze-host"]
_SPEC = re.compile(r"(?P<turbine>[-+]?\d+)@(?P<at>[-+]?\d+(?:\.\d*)?)"
                   r"(?::(?P<dur>[-+]?\d+(?:\.\d*)?))?")
TURBINE_HELP = "TURBINE is the turbine number, counted from 1 as in the paper (WT1 = 1)"


class FaultPlanError(UsageError):
    """A fault spec or plan was refused; the message names the flag, the spec and the rule."""


@dataclass(frozen=True, order=True)
class Fault:
    at_s: float
    kind: FaultKind
    turbine: int  # 0-based index; people read and type :attr:`number`
    duration_s: float = 0.0
    host: int | None = None  # agent host of a "kill-host" / "freeze-host" (turbine = −1)

    @property
    def number(self) -> int:
        """The turbine number people read and type (WT1 = 1)."""
        return self.turbine + 1

    @property
    def end_s(self) -> float:
        return self.at_s + self.duration_s

    def spec(self) -> str:
        """As typed on the command line, e.g. ``--freeze-agent 5@300:30``."""
        tail = f":{self.duration_s:g}" if self.kind in ("freeze", "freeze-host") else ""
        if self.host is not None:
            return f"--{self.kind} {self.host}@{self.at_s:g}{tail}"
        return f"--{self.kind}-agent {self.number}@{self.at_s:g}{tail}"


def parse_fault(kind: FaultKind, text: str, n_turbines: int, duration_s: float) -> Fault:
    """Parse one ``--KIND-agent`` value; errors name the flag and the allowed form and range."""
    flag = f"--{kind}-agent"
    m = _SPEC.fullmatch(text.strip())
    form = "TURBINE@TIME:DURATION" if kind == "freeze" else "TURBINE@TIME"
    if m is None or (kind == "freeze") != (m["dur"] is not None):
        raise FaultPlanError(f"{flag} {text!r}: expected {form} (e.g. "
                             f"{'5@300:30' if kind == 'freeze' else '12@120'}; {TURBINE_HELP})")
    number, at = int(m["turbine"]), float(m["at"])
    if not 1 <= number <= n_turbines:
        raise FaultPlanError(f"{flag} {text!r}: no turbine {number} (allowed: 1..{n_turbines}, "
                             "WT1 = 1)")
    if not 0 <= at < duration_s:
        raise FaultPlanError(f"{flag} {text!r}: time {at:g} s outside the run (allowed: "
                             f"0 ≤ t < {duration_s:g} s)")
    dur = float(m["dur"]) if m["dur"] is not None else 0.0
    if kind == "freeze" and dur <= 0:
        raise FaultPlanError(f"{flag} {text!r}: duration must be > 0 s")
    if kind == "freeze" and at + dur > duration_s:
        raise FaultPlanError(f"{flag} {text!r}: the freeze ends at {at + dur:g} s, after the "
                             f"run ({duration_s:g} s); shorten it")
    return Fault(at, kind, number - 1, dur)


def check_plan(faults: list[Fault]) -> None:
    """Refuse a plan whose faults contradict each other (see module doc), naming both specs."""
    by_turbine: dict[int, list[Fault]] = {}
    for f in sorted(faults, key=lambda f: (f.at_s, f.kind != "kill")):
        by_turbine.setdefault(f.turbine, []).append(f)
    for plan in by_turbine.values():
        down: Fault | None = None  # the kill that took the agent down, if it is down
        frozen: Fault | None = None  # the freeze window open last
        for f in plan:
            if frozen is not None and f.at_s < frozen.end_s:
                raise FaultPlanError(
                    f"{f.spec()} falls inside the freeze {frozen.spec()} (until "
                    f"{frozen.end_s:g} s): one fault per agent at a time")
            if f.kind == "restart":
                if down is None:
                    raise FaultPlanError(
                        f"{f.spec()}: agent {f.number} is not down at {f.at_s:g} s (restart "
                        "only an agent killed earlier, e.g. --kill-agent "
                        f"{f.number}@{max(f.at_s - 60.0, 0.0):g})")
                if f.at_s <= down.at_s:
                    raise FaultPlanError(f"{f.spec()} must come after {down.spec()}")
                down = None
            elif down is not None:
                raise FaultPlanError(
                    f"{f.spec()}: agent {f.number} is down since {down.spec()} (restart it first "
                    "with --restart-agent)")
            elif f.kind == "kill":
                down = f
            else:
                frozen = f


def parse_faults(kills: list[str], freezes: list[str], restarts: list[str], n_turbines: int,
                 duration_s: float) -> list[Fault]:
    """Parse and check a whole plan; sorted by time."""
    faults = [parse_fault("kill", t, n_turbines, duration_s) for t in kills]
    faults += [parse_fault("freeze", t, n_turbines, duration_s) for t in freezes]
    faults += [parse_fault("restart", t, n_turbines, duration_s) for t in restarts]
    check_plan(faults)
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
