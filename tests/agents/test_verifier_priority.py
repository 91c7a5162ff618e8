"""The aggregator's verification worker yields the cores from its first instant, imports too."""

from __future__ import annotations

import os

from agents.verifier import NICE_MAX, VERIFIER_NICE, Verifier, verifier_niceness
from wfdmpc.config import load_scenario
from wfdmpc.control.params import qp_parameters


def test_the_verifier_runs_below_the_aggregator_before_it_has_imported_anything() -> None:
    """Its start-up (a fresh interpreter importing numpy, scipy.sparse, Clarabel: 0.4 s of CPU)
    falls in the deployment's start-up, where every role imports at once on 2 cores."""
    own = os.getpriority(os.PRIO_PROCESS, 0)
    verifier = Verifier(qp_parameters(load_scenario("wfsim-9turb")))
    try:
        pid = verifier._proc.pid
        assert pid is not None
        # read at once: the worker's own interpreter has not reached its code yet
        assert os.getpriority(os.PRIO_PROCESS, pid) == verifier_niceness(own)
    finally:
        assert verifier.close(drain_s=1.0) == []
    assert not verifier._proc.is_alive()


def test_the_verifier_niceness_is_the_lowest_priority_whatever_the_parents() -> None:
    """+19 on a parent at 0; a reniced parent's worker is capped at Linux's 19, never above."""
    assert verifier_niceness(0) == NICE_MAX == VERIFIER_NICE
    assert verifier_niceness(5) == NICE_MAX
    assert verifier_niceness(-3) == 16
