"""The reference role: the frequency block (paper eq. 5) on the bus.

On every step announcement of the plant (``plant/step``, checked by
:mod:`wfdmpc.bus.control_guard`: a step out of order or out of the run is dropped and counted)
it publishes P_ref(k), k = 1..M, with the dispatch command, the measured frequency and P_ref
at the step's own time. When the plant announces the end of a complete run (``plant/end`` at
the last step) it publishes one more, for the run's end time: the plant records each step's
power beside the reference it received for the next step's time, the last step's included.
The farm's available power comes from the same starting state the plant uses (the spin-up and
warm-up caches), so every role sees the same signal.
"""

from __future__ import annotations

import argparse

from wfdmpc.bus.control_guard import ControlGuard
from wfdmpc.bus.endpoint import Received
from wfdmpc.bus.schema import Command, Control, Reference
from wfdmpc.closedloop.warmup_cache import start_available_power_W
from wfdmpc.launch.role import (
    RoleContext,
    StopFlag,
    add_role_arguments,
    is_launcher_gone,
    role_context,
    write_role_report,
)
from wfdmpc.signals import GridReference


def run_reference(ctx: RoleContext) -> int:
    sc = ctx.scenario
    h, M = sc.plant.time.h, sc.control.horizon
    available_W = start_available_power_W(sc)
    reference = GridReference.for_scenario(sc, available_W)
    stop = StopFlag()
    published = 0
    guard = ControlGuard(ctx.keys, sc.controlled_steps, h)
    with ctx.endpoint("reference", 0) as bus:
        for sel, kind in ctx.keys.subscriptions("reference"):
            bus.subscribe(sel, kind)
        bus.announce()
        print(f"reference: on the bus as farm '{ctx.keys.farm}'; P_ref(k), k = 1..{M}, on "
              f"every step announcement (available power {available_W / 1e6:.2f} MW)", flush=True)
        while not stop:
            event = bus.recv(timeout_s=0.5)
            if is_launcher_gone(event, ctx):
                break
            if not isinstance(event, Received) or not isinstance(event.message, Control):
                continue
            msg = event.message
            if not guard.admit(event.key, msg):
                continue
            if msg.command is Command.STOP:
                run_end = ctx.keys.parse(event.key).topic == "plant_end" \
                    and msg.step == sc.controlled_steps - 1
                if run_end:  # the reference at the end time, for the plant's last record
                    bus.publish(ctx.keys.reference(), _reference(reference, msg.step + 1, h, M))
                    published += 1
                print(f"reference: STOP after {published} references", flush=True)
                break
            if msg.command is not Command.STEP:
                continue
            bus.publish(ctx.keys.reference(), _reference(reference, msg.step, h, M))
            published += 1
        write_role_report(ctx, "reference", bus.counters(), published=published,
                          **guard.report())
    return 0


def _reference(reference: GridReference, step: int, h: float, M: int) -> Reference:
    """Step ``step``'s message: the horizon control plans on and the values at t = step·h."""
    t_s = step * h
    now = reference.at(t_s)
    return Reference(step=step, time_s=t_s, p_ref_W=reference.horizon(t_s, M, h),
                     p_cmd_W=now.p_cmd_W, f_Hz=now.f_meas_Hz, dfdt_Hz_per_s=now.dfdt_Hz_per_s,
                     p_ref_now_W=now.p_ref_W)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reference", help="run the frequency block (P_ref) on the bus")
    add_role_arguments(p)
    p.set_defaults(func=lambda args: run_reference(role_context(args)))
