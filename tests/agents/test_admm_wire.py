"""ADMM messages survive the bus codec unchanged (the wire layout is the only packing)."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.wire import (
    broadcast_from_bus,
    broadcast_to_bus,
    iterate_from_bus,
    iterate_to_bus,
)
from wfdmpc.bus.codec import Limits, decode, encode
from wfdmpc.qp.instance import QPParameters

M = 10
LIMITS = Limits(3, M)


def _same(a, b):
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y or (x != x and y != y), name


def test_iterates_and_broadcasts_round_trip():
    params = QPParameters(horizon=M)
    agents = [AdmmAgent(params, i, 3) for i in range(3)]
    coord = AdmmCoordinator(params, 3)
    coord.begin_step(0, np.full(M, 1.2e7))
    first = {i: a.begin_step(0, 8.0 - i, 1.5, 1.5) for i, a in enumerate(agents)}
    for it in first.values():
        back, ct = iterate_from_bus(decode(encode(iterate_to_bus(it, 3.0, None), LIMITS), LIMITS))
        assert ct is None
        _same(it, back)
    b = coord.update(first)
    for _ in range(3):
        wire = decode(encode(broadcast_to_bus(b, 3.0), LIMITS), LIMITS)
        _same(b, broadcast_from_bus(wire))
        its = {i: a.iterate(b) for i, a in enumerate(agents)}
        for i, it in its.items():
            msg = iterate_to_bus(it, 3.0, agents[i].iteration_commands(b.iteration))
            back, ct = iterate_from_bus(decode(encode(msg, LIMITS), LIMITS))
            _same(it, back)
            np.testing.assert_array_equal(ct, agents[i].iteration_commands(b.iteration))
        b = coord.update(its)


def test_malformed_extras_are_refused():
    params = QPParameters(horizon=M)
    it = AdmmAgent(params, 0, 3).begin_step(0, 8.0, 1.5, 1.5)
    msg = iterate_to_bus(it, 0.0, None)
    import dataclasses

    for extras in (np.zeros(3), np.concatenate([msg.extras, [1.0]]),
                   np.concatenate([[0.5], msg.extras[1:]])):
        with pytest.raises(ValueError):
            iterate_from_bus(dataclasses.replace(msg, extras=extras))
