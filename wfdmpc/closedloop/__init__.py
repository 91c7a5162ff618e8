"""Closed-loop runs: plant, sensors, observer and controller in one process.

The loop's names load on first use (PEP 562): a role that reads the warm-up cache
(:mod:`wfdmpc.closedloop.warmup_cache`) does not import the loop, the plant and the solvers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wfdmpc.lazy import lazy_attributes

if TYPE_CHECKING:
    from wfdmpc.closedloop.loop import make_controller, run_closed_loop

# attribute -> module that defines it (loaded on first access)
_LAZY: dict[str, str] = {
    "make_controller": "wfdmpc.closedloop.loop", "run_closed_loop": "wfdmpc.closedloop.loop",
}
__all__ = ["make_controller", "run_closed_loop"]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)
