"""Closed-loop runs: plant, sensors, observer and controller in one process."""

from wfdmpc.closedloop.loop import make_controller, run_closed_loop

__all__ = ["make_controller", "run_closed_loop"]
