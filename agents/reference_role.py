"""The reference role: the frequency block (paper eq. 5) on the bus.

On every step announcement of the plant it publishes P_ref(k), k = 1..M, with the dispatch
command and the measured frequency. The farm's available power comes from the same spun-up
plant state the plant uses (the spin-up cache), so every role sees the same signal.
"""

from __future__ import annotations

import argparse

from plant import spun_up_with_available_power
from wfdmpc.bus.endpoint import Received
from wfdmpc.bus.schema import Command, Control, Kind, Reference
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
    _, available_W = spun_up_with_available_power(sc.plant)
    reference = GridReference.for_scenario(sc, available_W)
    stop = StopFlag()
    published = 0
    with ctx.endpoint("reference", 0) as bus:
        bus.subscribe(ctx.keys.control(), Kind.CONTROL)
        bus.announce()
        while not stop:
            event = bus.recv(timeout_s=0.5)
            if is_launcher_gone(event, ctx):
                break
            if not isinstance(event, Received) or not isinstance(event.message, Control):
                continue
            msg = event.message
            if msg.command is Command.STOP:
                break
            if msg.command is not Command.STEP:
                continue
            t_s = msg.step * h
            now = reference.at(t_s)
            bus.publish(ctx.keys.reference(), Reference(
                step=msg.step, time_s=t_s, p_ref_W=reference.horizon(t_s, M, h),
                p_cmd_W=now.p_cmd_W, f_Hz=now.f_meas_Hz, dfdt_Hz_per_s=now.dfdt_Hz_per_s))
            published += 1
        write_role_report(ctx, "reference", bus.counters(), published=published)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reference", help="run the frequency block (P_ref) on the bus")
    add_role_arguments(p)
    p.set_defaults(func=lambda args: run_reference(role_context(args)))
