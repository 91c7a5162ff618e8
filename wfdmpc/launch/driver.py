"""The launcher's part on the bus, one driver for every deployment (local or across hosts).

:func:`wait_tokens` waits for the liveliness token of every role a run needs; :func:`follow`
publishes START and follows the plant's STEP barrier (``plant/step``) until its STOP
(``plant/end``), or until the plant's token goes, or a timeout; every control message passes a
:class:`~wfdmpc.bus.control_guard.ControlGuard`, and an exception aborts the run (STOP on
``control``). The local launcher (:mod:`wfdmpc.launch.deployment`) adds its process
checks and fault injection through the hooks; the session for roles started elsewhere
(:mod:`wfdmpc.launch.netns`) uses them as they are.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Endpoint, Liveness, Received
from wfdmpc.bus.schema import Command, Control
from wfdmpc.launch.plan import needed_tokens

POLL_S = 0.2


def wait_tokens(bus: Endpoint, n_turbines: int, timeout_s: float,
                check: Callable[[], None] | None = None) -> tuple[str, ...]:
    """Wait for every token of :func:`needed_tokens`; return the ones still missing after
    ``timeout_s`` ('role/id', sorted; empty: all there). ``check()`` may raise to abort
    (e.g. a role process exited)."""
    need = needed_tokens(n_turbines)
    deadline = time.monotonic() + timeout_s
    while not need <= bus.alive_peers():
        if check is not None:
            check()
        if time.monotonic() > deadline:
            return tuple(sorted(f"{r}/{i}" for r, i in need - bus.alive_peers()))
        bus.recv(timeout_s=POLL_S)
    return ()


def follow(bus: Endpoint, steps: int, timeout_s: float = math.inf, *, h_s: float,
           on_start: Callable[[Endpoint], None] | None = None,
           on_step: Callable[[int], None] | None = None,
           on_liveness: Callable[[Liveness, int], None] | None = None,
           check: Callable[[int], str | None] | None = None,
           guard: ControlGuard | None = None) -> tuple[str, int]:
    """START the run and follow it; returns (status, steps announced).

    status: ``complete`` (the plant's STOP on ``plant/end`` after the last of ``steps``),
    ``interrupted`` (that STOP earlier, or the plant's token went), ``timeout``, or what
    ``check(steps_done)`` returned (it runs every poll and may also raise). ``on_step(step)``
    runs on each STEP announcement (``plant/step``), ``on_liveness(event, steps_done)`` on each
    token change. Control messages pass ``guard`` (a :class:`ControlGuard` of ``steps`` and
    ``h_s`` unless given): a command on a key not its own or an implausible step is dropped
    and counted, and can trigger no planned fault. If anything raises (a crashed role,
    Ctrl-C), STOP on ``control`` aborts the run so that the other roles end in order.
    """
    keys = bus.keys
    guard = guard if guard is not None else ControlGuard(keys, steps, h_s)
    bus.publish(keys.control(), Control(step=0, time_s=0.0, command=Command.START))
    done = 0
    try:
        if on_start is not None:
            on_start(bus)
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            if check is not None and (status := check(done)) is not None:
                return status, done
            event = bus.recv(timeout_s=POLL_S)
            if isinstance(event, Liveness):
                if event.role == "plant" and not event.alive:
                    return ("complete" if done >= steps else "interrupted"), done
                if on_liveness is not None:
                    on_liveness(event, done)
                continue
            if not (isinstance(event, Received) and isinstance(event.message, Control)):
                continue
            msg = event.message
            if not guard.admit(event.key, msg):
                continue  # counted; an implausible step must not trigger a planned fault
            topic = keys.parse(event.key).topic
            if topic == "plant_end" and msg.command is Command.STOP:
                return (("complete" if msg.step + 1 >= steps else "interrupted"),
                        max(done, msg.step + 1))
            if topic == "plant_step" and msg.command is Command.STEP:
                done = max(done, msg.step + 1)
                if on_step is not None:
                    on_step(msg.step)
    except BaseException:
        abort(bus, done, h_s)
        raise
    return "timeout", done


def abort(bus: Endpoint, step: int, h_s: float) -> None:
    """STOP on ``control``: the launcher aborts the run (every role ends in order)."""
    bus.publish(bus.keys.control(), Control(step=step, time_s=step * h_s, command=Command.STOP))
