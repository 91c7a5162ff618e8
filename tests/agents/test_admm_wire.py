"""ADMM messages survive the bus codec unchanged (the wire layout is the only packing)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wfdmpc.admm.agent import AdmmAgent
from wfdmpc.admm.coordinator import AdmmCoordinator
from wfdmpc.admm.wire import (
    block_to_host,
    blocks_from_host,
    broadcast_from_bus,
    broadcast_to_bus,
    iterate_from_bus,
    iterate_to_bus,
    pack_iterates,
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

    for extras in (np.zeros(3), np.concatenate([msg.extras, [1.0]]),
                   np.concatenate([[0.5], msg.extras[1:]])):
        with pytest.raises(ValueError):
            iterate_from_bus(dataclasses.replace(msg, extras=extras))


def test_a_hosts_batch_on_the_wire_is_what_its_agents_send_one_by_one():
    """block_to_host (a host's batch at once) gives the message pack_iterates gives for the
    same agents' iterates packed one by one, and blocks_from_host reads the block back exactly
    — also for a subset of its rows (an agent of the host frozen or gone)."""
    params = QPParameters(horizon=M)
    N, limits = 5, Limits(5, M)
    agents = [AdmmAgent(params, i, N) for i in range(N)]
    coord = AdmmCoordinator(params, N)
    coord.begin_step(0, np.full(M, 2e7))
    first = {i: a.begin_step(0, 7.0 + 0.3 * i, 1.5, 1.5) for i, a in enumerate(agents)}
    batch = AdmmAgent.batched(agents)
    b = coord.update(first)
    for _ in range(4):  # into the Anderson memory: Gram parts of growing length
        block = batch.iterate(b)
        for rows in (list(range(N)), [0, 2, 3]):
            msg = block_to_host(1, block, rows, 3.0)
            one_by_one = pack_iterates(1, [iterate_to_bus(block.local_iterate(j), 3.0,
                                                          block.ct[j]) for j in rows])
            _same(msg, one_by_one)
            blocks, odd = blocks_from_host(decode(encode(msg, limits), limits), M)
            assert len(blocks) == 1 and odd == []
            _same(blocks[0], block.rows(np.array(rows)))
        b = coord.update_blocks([block])


def test_a_host_message_with_odd_anderson_parts_keeps_the_honest_rows_as_a_block():
    params = QPParameters(horizon=M)
    agents = [AdmmAgent(params, i, 3) for i in range(3)]
    coord = AdmmCoordinator(params, 3)
    coord.begin_step(0, np.full(M, 1.2e7))
    b = coord.update({i: a.begin_step(0, 8.0 - i, 1.5, 1.5) for i, a in enumerate(agents)})
    for _ in range(3):
        its = {i: a.iterate(b) for i, a in enumerate(agents)}
        b = coord.update(its)
    msgs = [iterate_to_bus(its[i], 0.0, agents[i].iteration_commands(b.iteration - 1))
            for i in range(3)]
    e = np.asarray(msgs[1].extras)
    head = e[:11].copy()
    head[10] += 1  # turbine 1 claims one more ⟨ΔF_j, F⟩ than Gram entries
    cut = 11 + int(e[9])
    forged = np.concatenate([head, e[11:cut], [0.5], e[cut:]])
    msgs[1] = dataclasses.replace(msgs[1], extras=forged)
    blocks, odd = blocks_from_host(pack_iterates(0, msgs), M)
    assert [blk.turbines.tolist() for blk in blocks] == [[0, 2]]
    assert [it.turbine for it, _ in odd] == [1]
    assert odd[0][0].gram_rhs.size == odd[0][0].gram_row.size + 1
