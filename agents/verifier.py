"""The aggregator's verification worker: the centralized QP on exactly the agents' data.

It runs in its own process (spawn), fed through a queue, so that solving the centralized QP never
delays the control loop, whatever the GIL does inside the solver; and at the lowest scheduling
priority (:data:`VERIFIER_NICE`): where the machine has fewer cores than the deployment has busy
processes (2 cores, a plant, two agent hosts and the aggregator), the check takes the cores'
idle time, not the control loop's, and catches up between steps (its answers are due a step or
two later, the audit keeps AUDIT_KEEP_STEPS). Niceness +5 was not low enough: sharing a core
with an agent host (Linux weights 335 against 1024), its 20 ms per step of the 64-agent farm
slowed that host, and the ADMM waits for the slowest: bench admm --agents 64 took 0.094–0.100
s per step at +5 against 0.076–0.081 at +19 (2 runs each, alternating, 30/30 steps verified).
On a quiet machine, where the worker finds an idle core, the niceness makes no difference.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue
import time
from dataclasses import dataclass

import numpy as np

from wfdmpc.io.lifeline import die_with_parent
from wfdmpc.qp.clarabel_qp import ClarabelFarmQP
from wfdmpc.qp.instance import QPParameters, QPStepData
from wfdmpc.qp.prediction import objective_SI

VERIFIER_NICE = 19  # niceness added to the worker's, up to NICE_MAX (see the module doc)
NICE_MAX = 19  # Linux's lowest priority

@dataclass(frozen=True)
class VerifyTask:
    step: int
    live: tuple[int, ...]  # turbines in the ADMM set, rows of the arrays below
    U_mps: np.ndarray
    ct_filtered: np.ndarray
    ct_prev: np.ndarray
    p_ref_W: np.ndarray
    ct_dist: np.ndarray  # (len(live), M) the agents' commands
    info: dict  # ADMM stats of the step, passed through


@dataclass(frozen=True)
class VerifyResult:
    step: int
    max_ct_gap: float
    rel_objective_gap: float
    objective_dist: float
    objective_cent: float
    central_wall_s: float
    status: str
    info: dict
    farthest_turbine: int = -1  # the live turbine whose commands were farthest off (−1: none)


def verify(params: QPParameters, solvers: dict, task: VerifyTask) -> VerifyResult:
    """Solve the centralized QP over the live set and compare with the distributed answer."""
    n = len(task.live)
    if n not in solvers:
        solvers[n] = ClarabelFarmQP(params, n)
    data = QPStepData(U_mps=task.U_mps, ct_filtered=task.ct_filtered, ct_prev=task.ct_prev,
                      p_ref_W=task.p_ref_W)
    t0 = time.perf_counter()
    sol = solvers[n].solve(data)
    wall = time.perf_counter() - t0
    if not sol.status.usable:
        return VerifyResult(task.step, float("nan"), float("nan"), float("nan"), float("nan"),
                            wall, sol.status.value, task.info)
    j_dist = objective_SI(params, data, task.ct_dist)
    j_cent = sol.objective
    gap = np.abs(task.ct_dist - sol.ct)
    return VerifyResult(
        step=task.step, max_ct_gap=float(np.max(gap)),
        farthest_turbine=int(task.live[int(np.argmax(np.max(gap, axis=1)))]),
        rel_objective_gap=float((j_dist - j_cent) / max(abs(j_cent), 1e-300)),
        objective_dist=float(j_dist), objective_cent=float(j_cent), central_wall_s=wall,
        status=sol.status.value, info=task.info)


def _worker(params: QPParameters, tasks: mp.Queue, results: mp.Queue, parent_pid: int,
            niceness: int) -> None:
    die_with_parent(parent_pid)  # a SIGKILLed aggregator leaves no verifier behind
    _lower_priority(0, niceness)  # the parent has already, unless it lost the race
    solvers: dict = {}
    while True:
        task = tasks.get()
        if task is None:
            return
        results.put(verify(params, solvers, task))


def verifier_niceness(own: int) -> int:
    """The worker's niceness under a parent of niceness ``own``."""
    return min(own + VERIFIER_NICE, NICE_MAX)


def _lower_priority(pid: int, niceness: int) -> None:
    """Set process ``pid``'s (0: this one's) niceness to ``niceness`` if that lowers it."""
    with contextlib.suppress(OSError):  # gone already, or not ours: it keeps its priority
        if os.getpriority(os.PRIO_PROCESS, pid) < niceness:
            os.setpriority(os.PRIO_PROCESS, pid, niceness)


class Verifier:
    """A spawn-started worker process; ``submit`` never blocks, ``results`` drains."""

    def __init__(self, params: QPParameters) -> None:
        ctx = mp.get_context("spawn")
        self._tasks: mp.Queue = ctx.Queue()
        self._results: mp.Queue = ctx.Queue()
        niceness = verifier_niceness(os.getpriority(os.PRIO_PROCESS, 0))
        self._proc = ctx.Process(target=_worker,
                                 args=(params, self._tasks, self._results, os.getpid(),
                                       niceness),
                                 daemon=True, name="wfdmpc-verifier")
        self._proc.start()
        # at once, not when the worker runs: its start-up (a new interpreter importing numpy,
        # scipy.sparse and Clarabel, 0.4 s of CPU) falls in the deployment's start-up, where
        # every role is importing at the same time on too few cores
        if self._proc.pid is not None:
            _lower_priority(self._proc.pid, niceness)
        self.pending = 0

    def submit(self, task: VerifyTask) -> None:
        self._tasks.put(task)
        self.pending += 1

    def results(self, wait_s: float = 0.0) -> list[VerifyResult]:
        out = []
        deadline = time.monotonic() + wait_s
        while self.pending:
            try:
                out.append(self._results.get(timeout=max(deadline - time.monotonic(), 0.0))
                           if wait_s else self._results.get_nowait())
            except queue.Empty:
                break
            self.pending -= 1
        return out

    def close(self, drain_s: float = 30.0) -> list[VerifyResult]:
        """Finish the queued tasks (up to ``drain_s``), stop the worker, return the results."""
        out = []
        deadline = time.monotonic() + drain_s
        while self.pending and time.monotonic() < deadline:
            out += self.results(wait_s=min(1.0, max(deadline - time.monotonic(), 0.01)))
        self._tasks.put(None)
        self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        return out
