"""Iterates no honest agent can send are dropped and counted, and cannot crash the aggregator.

A negative squared norm made the coordinator's square root raise (the aggregator process died);
Anderson parts of another length than the other agents' made its Gram update raise. Both are
now a lie like an implausible power: the iterate is dropped and counted, its agent is out of
the step at once and excluded after LIE_LIMIT lies; the farm goes on and verifies.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from farm_harness import Farm

from agents.plausibility import LIE_LIMIT, LIES_REASON, impossible_iterate, impossible_rows
from wfdmpc.admm.batch import IterateBlock
from wfdmpc.admm.messages import LocalIterate
from wfdmpc.bus.schema import AdmmIterate

LIAR = 4
_HEAD = 11  # evaluated, 8 scalars, two Anderson lengths (wfdmpc/admm/wire.py)


def _iterate(**change) -> LocalIterate:
    M = 10
    it = LocalIterate(step=0, iteration=2, turbine=1, evaluated=True, power_W=np.ones(M),
                      mean_force_N=np.ones(M), state_power_W=np.ones(M),
                      state_force_N=np.ones(M), gain_power_W=1e6, price_gain=0.3,
                      gram_row=np.ones(2), gram_rhs=np.ones(2), residual_sq=1e-4,
                      dual_sq=1e-4, x_sq=3.0, z_sq=3.0, dual_var_sq=1.0, fixed_point_sq=1e-4)
    return dataclasses.replace(it, **change)


@pytest.mark.parametrize("change, word", [
    ({"residual_sq": -1.0}, "residual_sq"), ({"fixed_point_sq": -1e-30}, "fixed_point_sq"),
    ({"price_gain": -0.1}, "gains"), ({"gain_power_W": -1.0}, "gains"),
    ({"gram_row": np.ones(3)}, "Anderson"), ({"gram_row": np.ones(6), "gram_rhs": np.ones(6)},
                                             "Anderson"),
])
def test_impossible_iterates_are_named(change, word) -> None:
    assert impossible_iterate(_iterate(), 5) is None
    why = impossible_iterate(_iterate(**change), 5)
    assert why is not None and word in why
    # the aggregator's check of a host's block flags the same rows (a block holds equal-length
    # Anderson parts only: an iterate whose two parts differ never reaches one)
    bad = _iterate(**change)
    if bad.gram_row.size == bad.gram_rhs.size:
        honest = _iterate(turbine=2, gram_row=np.ones(bad.gram_row.size),
                          gram_rhs=np.ones(bad.gram_row.size))
        block = IterateBlock.of_iterates([honest, bad])
        expect = [False, True] if bad.gram_row.size <= 5 else [True, True]
        assert impossible_rows(block, 5).tolist() == expect


def _negative_residual(i: int, msg: object) -> object:
    if i == LIAR and isinstance(msg, AdmmIterate) and msg.extras[0] == 1.0:
        extras = np.array(msg.extras)
        extras[3] = -1e6  # residual_sq: the coordinator's √ of the sum would raise
        return dataclasses.replace(msg, extras=extras)
    return msg


def _long_anderson(i: int, msg: object) -> object:
    if i == LIAR and isinstance(msg, AdmmIterate) and msg.extras[0] == 1.0:
        e = np.asarray(msg.extras)
        n_row, n_rhs = int(e[_HEAD - 2]), int(e[_HEAD - 1])
        head = e[:_HEAD].copy()
        head[_HEAD - 2:] += 1  # one more entry in each (still within the memory at first)
        row = e[_HEAD:_HEAD + n_row]
        rhs = e[_HEAD + n_row:_HEAD + n_row + n_rhs]
        extras = np.concatenate([head, row, [1.0], rhs, [1.0], e[_HEAD + n_row + n_rhs:]])
        return dataclasses.replace(msg, extras=extras)
    return msg


@pytest.mark.parametrize("tamper", [_negative_residual, _long_anderson])
def test_an_impossible_iterate_is_a_lie_not_a_crash(tamper) -> None:
    farm = Farm(tamper=tamper)
    steps = LIE_LIMIT + 2
    for step in range(steps):
        farm.run_step(step)
    farm.verify_pending()
    agg = farm.agg
    # one strike per step (every impossible message is dropped and counted): excluded in the
    # LIE_LIMIT-th step in a row with lies
    assert agg.messages_dropped["impossible iterate"] >= LIE_LIMIT
    assert [d["step"] for d in agg.dropped if d["reason"] == LIES_REASON] == [LIE_LIMIT - 1]
    assert agg.liars.excluded == {LIAR} and agg.liars.reasons[LIAR] == LIES_REASON
    assert {d["turbine"] for d in agg.dropped} == {LIAR}
    assert agg.dropped[-1]["reason"] == LIES_REASON
    # every step ends over the honest agents, at the centralized answer
    assert len(farm.results) == steps
    for r in farm.results.values():
        assert LIAR + 1 not in r.info["live_turbines"]
        assert r.info["status"] == "optimal" and r.max_ct_gap <= 1e-3, r.info
