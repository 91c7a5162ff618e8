"""Proportional dispatch: what farm controllers do without MPC.

Each turbine gets P_ref × its share of the available power, P_avail,i = κ_P U_i³ C'_T,max (capped
at rated). The implied C'_T command is held inside the bounds and the rate limit, so the baseline
respects the same constraints as the MPC.
"""

from __future__ import annotations

import numpy as np

from wfdmpc.control.base import ControlAction, FarmObservation
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.qp.instance import QPParameters


class ProportionalController:
    def __init__(self, params: QPParameters, n_turbines: int) -> None:
        self.params = params
        self.n_turbines = n_turbines

    def compute(self, observation: FarmObservation, p_ref_W: np.ndarray) -> ControlAction:
        p = self.params
        U3 = np.maximum(observation.U_mps, 0.0) ** 3
        available = p.kappa_P * U3 * p.ct_max
        if p.p_rated_W is not None:
            available = np.minimum(available, p.p_rated_W)
        total = float(available.sum())
        share = available / total if total > 0 else np.full(self.n_turbines, 1 / self.n_turbines)
        target_W = float(p_ref_W[0]) * share
        # The C'_T the target stands for at today's wind, then bounded and rate-limited.
        with np.errstate(divide="ignore", invalid="ignore"):
            ct_cmd = np.where(U3 > 0, target_W / (p.kappa_P * U3), p.ct_max)
        lo = np.maximum(p.ct_min, observation.ct_prev - p.dct_max)
        hi = np.minimum(p.ct_max, observation.ct_prev + p.dct_max)
        ct_cmd = np.clip(ct_cmd, lo, hi)
        return ControlAction(
            power_setpoint_W=power_setpoint_W(p, observation.U_mps, observation.ct_filtered, ct_cmd,
                                              form="command"),
            ct_command=ct_cmd)
