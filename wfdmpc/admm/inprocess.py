"""ADMM without a transport: N agents and the aggregator in one process (FarmQPSolver contract).

Same messages and the same math as the bus deployment; the loop just hands the messages over.
This is what ``wfdmpc mpc solve --method admm`` runs.
"""

from __future__ import annotations

import time

import numpy as np

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator, AdmmStats
from wfdmpc.admm.local_qp import LocalInfeasible
from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.qp.instance import QPParameters, QPSolution, QPStepData, SolveStatus
from wfdmpc.qp.prediction import objective_SI
from wfdmpc.qp.scaling import check_step


class InProcessADMM:
    """The farm QP of DESIGN §4 by distributed ADMM, run in-process.

    Keeps the agents' states across ``solve`` calls: each call warm-starts from the previous
    step's time-shifted state and duals (``settings.warm_start``); ``reset()`` forgets them.
    """

    def __init__(self, params: QPParameters, n_turbines: int,
                 settings: AdmmSettings | None = None) -> None:
        self.params, self.n_turbines = params, n_turbines
        self.settings = settings or AdmmSettings()
        self.agents = [AdmmAgent(params, i, n_turbines, self.settings)
                       for i in range(n_turbines)]
        self.coordinator = AdmmCoordinator(params, n_turbines, self.settings)
        self._step = 0
        self._warm = False

    def reset(self) -> None:
        """Forget the warm state: the next solve starts cold."""
        self._warm = False

    @property
    def last_stats(self) -> AdmmStats:
        return self.coordinator.stats

    def solve(self, data: QPStepData, *, warm: QPSolution | None = None,
              live: set[int] | None = None) -> QPSolution:
        """Solve one step. ``warm`` is accepted for the solver contract; the ADMM warm start
        uses the agents' own states (which hold the duals a QPSolution lacks).

        ``live`` restricts the farm to a subset of turbines (the others get NaN commands and
        are left out of the sums; covering their share of P_ref is the caller's business).
        """
        del warm  # the agents keep richer warm state than a QPSolution carries
        check_step(self.params, data, self.n_turbines)
        t0 = time.perf_counter()
        step = self._step
        self._step += 1
        live_set = set(range(self.n_turbines)) if live is None else set(live)
        coord = self.coordinator
        coord.begin_step(step, data.p_ref_W, live_set)
        ct = np.full((self.n_turbines, self.params.horizon), np.nan)
        try:
            iterates = {i: self.agents[i].begin_step(step, float(data.U_mps[i]),
                                                     float(data.ct_filtered[i]),
                                                     float(data.ct_prev[i]), warm=self._warm)
                        for i in sorted(live_set)}
            b = coord.update(iterates)
            while not b.done:
                iterates = {i: self.agents[i].iterate(b) for i in sorted(live_set)}
                b = coord.update(iterates)
        except LocalInfeasible as exc:
            self._warm = False
            return QPSolution(ct=ct, objective=float("nan"), status=SolveStatus.INFEASIBLE,
                              solve_s=time.perf_counter() - t0,
                              iterations=coord.stats.iterations, info={"error": str(exc)})
        for i in sorted(live_set):
            ct[i] = self.agents[i].finish(b)
        self._warm = True
        stats = coord.stats
        if live is None:
            objective = objective_SI(self.params, data, ct)
        else:
            idx = sorted(live_set)
            sub = QPStepData(U_mps=data.U_mps[idx], ct_filtered=data.ct_filtered[idx],
                             ct_prev=data.ct_prev[idx], p_ref_W=data.p_ref_W)
            objective = objective_SI(self.params, sub, ct[idx])
        return QPSolution(
            ct=ct, objective=objective, status=stats.status,
            solve_s=time.perf_counter() - t0, iterations=stats.iterations,
            info={"primal_residual": stats.primal[-1] if stats.primal else float("nan"),
                  "dual_residual": stats.dual[-1] if stats.dual else float("nan"),
                  "restarts": stats.restarts, "mean_rho": stats.mean_rho,
                  "selected_iteration": stats.selected_iteration})
