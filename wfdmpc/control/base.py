"""The controller step contract: an observation of the farm in, power setpoints out.

``FarmController.compute(observation, p_ref_W) -> ControlAction``; the controller knows nothing of
the plant, the bus or files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from wfdmpc.qp.instance import SolveStatus


@dataclass(frozen=True)
class FarmObservation:
    """What a controller sees at t0 (shapes (N,)): estimates, not raw plant state."""

    time_s: float
    U_mps: np.ndarray  # rotor-disk wind speed estimate
    ct_filtered: np.ndarray  # ĉ(0): applied (lagged) C'_T estimate
    ct_prev: np.ndarray  # c(-1): the last C'_T command sent


@dataclass
class ControlAction:
    """Setpoints for the turbines and what it took to compute them."""

    power_setpoint_W: np.ndarray  # (N,) P_i*, sent to the turbines
    ct_command: np.ndarray  # (N,) c_i(0), the command the setpoint stands for
    solve_s: float = 0.0
    status: SolveStatus = SolveStatus.OPTIMAL
    objective: float = float("nan")  # J in SI units (MPC only)
    plan_ct: np.ndarray | None = None  # (N, M) planned commands (MPC only)
    info: dict = field(default_factory=dict)


class FarmController(Protocol):
    def compute(self, observation: FarmObservation, p_ref_W: np.ndarray) -> ControlAction:
        """``p_ref_W``: (M,) farm reference for k = 1..M."""
        ...
