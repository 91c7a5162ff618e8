"""Every role's check of a control message: right key for its command, plausible step.

Control is split by sender (:data:`wfdmpc.bus.topics.CONTROL_COMMANDS`): ``control`` carries
START and STOP (= abort) from the launcher or an operator, ``plant/step`` the plant's STEP and
``plant/end`` the plant's STOP at the end of the run. In a secure deployment the router's ACL
lets only those roles put those keys, so the key names the sender; on any bus a role drops a
command that does not belong to its key, and a step no honest sender would send:

* STEP t: 0 ≤ t < steps planned, t later than the last step seen and at most
  :data:`MAX_STEP_GAP` ahead of it (the plant steps one at a time; a lost announcement may
  make a role miss one), with ``time_s = t·h``;
* START: step 0; STOP: 0 ≤ step ≤ steps planned, and on ``plant/end`` not before the last step
  seen minus :data:`MAX_STEP_GAP`;
* ``turbine = −1`` (control is never about one turbine).

Dropped messages are counted by reason (the role's report carries them).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import Command, Control
from wfdmpc.bus.topics import CONTROL_COMMANDS

MAX_STEP_GAP = 3  # a role may miss this many step announcements in a row (lossy links)
TIME_TOLERANCE_S = 1e-6


@dataclass
class ControlGuard:
    """Admits or drops control messages of one role; ``last_step`` follows the run."""

    keys: FarmKeys
    steps_planned: int
    h_s: float
    last_step: int = -1
    dropped: Counter[str] = field(default_factory=Counter)

    @property
    def n_dropped(self) -> int:
        return sum(self.dropped.values())

    def seen(self, step: int) -> None:
        """The role has reached ``step`` by other means (its own data of that step)."""
        self.last_step = max(self.last_step, step)

    def admit(self, key: str, msg: Control) -> bool:
        """True if ``msg`` on ``key`` is one its sender may send, with a plausible step."""
        reason = self._reason(key, msg)
        if reason is not None:
            self.dropped[reason] += 1
            return False
        if msg.command is Command.STEP:
            self.last_step = msg.step
        return True

    def _reason(self, key: str, msg: Control) -> str | None:
        try:
            topic = self.keys.parse(key).topic
        except ValueError:
            return "not a control key"
        allowed = CONTROL_COMMANDS.get(topic)
        if allowed is None:
            return "not a control key"
        if msg.command not in allowed:
            return f"{msg.command.name} not allowed on {topic}"
        if msg.turbine != -1:
            return "turbine set"
        if msg.command is Command.START:
            return None if msg.step == 0 else "START step not 0"
        if msg.command is Command.STOP:
            if not 0 <= msg.step <= self.steps_planned:
                return "STOP step out of range"
            if topic == "plant_end" and msg.step < self.last_step - MAX_STEP_GAP:
                return "STOP step behind the run"
            return None
        if not 0 <= msg.step < self.steps_planned:
            return "STEP out of range"
        if msg.step <= self.last_step:
            return "STEP not after the last step"
        if msg.step > self.last_step + MAX_STEP_GAP:
            return "STEP too far ahead"
        if not math.isclose(msg.time_s, msg.step * self.h_s, rel_tol=0.0,
                            abs_tol=TIME_TOLERANCE_S * max(1.0, abs(msg.step * self.h_s))):
            return "STEP time_s is not step·h"
        return None

    def report(self) -> dict[str, object]:
        """For the role's report: ``control_dropped`` and its reasons."""
        return {"control_dropped": self.n_dropped,
                "control_dropped_by_reason": dict(self.dropped)}
