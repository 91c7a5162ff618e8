"""The paper's controller: the farm QP solved every step, first command applied (DESIGN §4)."""

from __future__ import annotations

import time

import numpy as np

from wfdmpc.control.base import ControlAction, FarmObservation
from wfdmpc.control.setpoint import power_setpoint_W
from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus
from wfdmpc.qp.registry import make_solver


class MpcController:
    """Receding-horizon farm QP; ``method`` is any key of ``SOLVER_METHODS``."""

    def __init__(self, params: QPParameters, n_turbines: int, method: str = "centralized",
                 setpoint_form: str = "paper-eq12") -> None:
        self.params = params
        self.method = method
        self.setpoint_form = setpoint_form
        self._solver = make_solver(method, params, n_turbines)
        self._last: QPSolution | None = None

    def step_data(self, observation: FarmObservation, p_ref_W: np.ndarray) -> QPStepData:
        """The QP data of this step, clipped into what the model can represent."""
        ct_filtered = np.clip(observation.ct_filtered, self.params.ct_min, self.params.ct_max)
        return QPStepData(U_mps=np.maximum(observation.U_mps, 0.0), ct_filtered=ct_filtered,
                          ct_prev=observation.ct_prev, p_ref_W=np.asarray(p_ref_W, float))

    def compute(self, observation: FarmObservation, p_ref_W: np.ndarray) -> ControlAction:
        data = self.step_data(observation, p_ref_W)
        t0 = time.perf_counter()
        sol = self._solver.solve(data, warm=self._last)
        wall = time.perf_counter() - t0
        if not sol.status.usable:
            # Never send garbage: hold the last command (feasible: within bounds, zero change).
            ct0 = np.clip(data.ct_prev, self.params.ct_min, self.params.ct_max)
            return ControlAction(
                power_setpoint_W=power_setpoint_W(self.params, data.U_mps, data.ct_filtered, ct0,
                                                  self.setpoint_form),
                ct_command=ct0, solve_s=wall, status=sol.status, info={"held": True})
        self._last = sol
        ct0 = sol.ct[:, 0]
        return ControlAction(
            power_setpoint_W=power_setpoint_W(self.params, data.U_mps, data.ct_filtered, ct0,
                                                  self.setpoint_form),
            ct_command=ct0, solve_s=wall, status=sol.status, objective=sol.objective,
            plan_ct=sol.ct, info={"iterations": sol.iterations, **sol.info})


__all__ = ["MpcController", "SolveStatus"]
