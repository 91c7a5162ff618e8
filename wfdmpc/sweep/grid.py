"""The paper's sweep grid (Zhong et al. §4): the w-series at s = 1 and the s-series at w = 1e3.

The point (w = 1e3, s = 1) belongs to both series and is run once, so a scenario has 8 runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

W_SERIES: tuple[float, ...] = (0.0, 1e2, 1e3, 1e4)  # fatigue weight w at s = 1 (paper Figs. 6a, 8)
S_SERIES: tuple[float, ...] = (1.0, 0.75, 0.5, 0.25, 0.0)  # split s at W_FOR_S (Figs. 6b, 9)
W_FOR_S: float = 1e3  # the fixed w of the s-series and of the paper's baseline (w = 1e3, s = 1)
S_FOR_W: float = 1.0  # the fixed s of the w-series (the controller of Boersma et al. 2019)
DEFAULT_SCENARIOS: tuple[str, ...] = ("paper-9ms", "paper-12ms")
# The points the paper's claims rest on (issue 11): run with extra seeds, and in the ablation;
# in the order a short sweep needs them ((1e3, 0.75) is in no claim, only in the comparison).
CLAIM_POINTS: tuple[tuple[float, float], ...] = (
    (0.0, 1.0), (1e3, 1.0), (1e3, 0.5), (1e4, 1.0), (1e3, 0.75))
# Keys a sweep seed k adds k to: the turbulence field and the reference (and the sensor noise,
# so that the realisations are independent).
SEED_KEYS: tuple[str, ...] = ("plant.site.turbulence_seed", "reference.power_command.seed",
                              "sensors.seed")


@dataclass(frozen=True)
class GridPoint:
    """One (w, s) of the sweep; ``w`` per N² (SI, as the paper), ``s`` in [0, 1]."""

    w: float
    s: float

    @property
    def name(self) -> str:
        """Run directory name, e.g. ``w1e3_s0.75``, ``w0_s1``."""
        return f"w{format_weight(self.w)}_s{self.s:g}"

    @property
    def in_w_series(self) -> bool:
        return self.s == S_FOR_W

    @property
    def in_s_series(self) -> bool:
        return self.w == W_FOR_S


def format_weight(w: float) -> str:
    """``0``, ``1e2``, ``1e3``, ``2.5e3`` … (short, stable, usable in file names)."""
    if w == 0:
        return "0"
    exponent = math.floor(math.log10(abs(w)))
    mantissa = w / 10**exponent
    if abs(mantissa - round(mantissa, 6)) < 1e-9 and exponent >= 2:
        return f"{round(mantissa, 6):g}e{exponent}"
    return f"{w:g}"


def claim_grid() -> list[GridPoint]:
    """The 5 points of :data:`CLAIM_POINTS`, in that order."""
    return [GridPoint(w, s) for w, s in CLAIM_POINTS]


def paper_grid() -> list[GridPoint]:
    """The 8 distinct (w, s) points: the w-series first, then the rest of the s-series."""
    points = [GridPoint(w, S_FOR_W) for w in W_SERIES]
    points += [GridPoint(W_FOR_S, s) for s in S_SERIES if GridPoint(W_FOR_S, s) not in points]
    return points
