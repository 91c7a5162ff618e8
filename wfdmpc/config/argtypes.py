"""Argument types that refuse out-of-range values at parse time, naming the allowed range.

argparse turns the ``ArgumentTypeError`` into ``wfdmpc …: error: argument --steps: …`` and exit
code 2, like every other usage error.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def int_range(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An ``int`` in ``[lo, hi]`` (``hi`` None: no upper bound)."""
    allowed = f"{lo}..{hi}" if hi is not None else f"≥ {lo}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not an integer (allowed: {allowed})") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"{value} is out of range (allowed: {allowed})")
        return value

    parse.__name__ = "integer"
    return parse


def positive_float(text: str) -> float:
    """A finite ``float`` > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (allowed: > 0)") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f"{value} is out of range (allowed: a finite number > 0)")
    return value
