"""ADMM messages ↔ bus messages: the one place that packs the ADMM's fields into the schema.

An :class:`~wfdmpc.admm.messages.LocalIterate` travels as a bus ``AdmmIterate``: its M-arrays
(power, mean force, commands) as named arrays, everything else in ``extras`` with this layout::

    [evaluated, gain_power_W, price_gain, residual_sq, dual_sq, x_sq, z_sq, dual_var_sq,
     fixed_point_sq, len(gram_row), len(gram_rhs), gram_row…, gram_rhs…,
     state_power_W (M)…, state_force_N (M)…]

The start-of-step iterate carries no power, force or commands yet (NaN in the ADMM message);
zeros stand in for them on the wire and ``evaluated`` = 0 says they are not data.
"""

from __future__ import annotations

import numpy as np

from wfdmpc.admm.batch import IterateBlock
from wfdmpc.admm.messages import GAIN_FIELDS, SQUARED_NORM_FIELDS, Broadcast, LocalIterate
from wfdmpc.bus.schema import AdmmBroadcast, AdmmIterate, HostIterates

# ``select_iteration`` of a broadcast that re-opens the step: an agent left the ADMM mid-step, so
# the live agents start the step again (same data, same warm start) over the new live set.
RESTART_STEP = -2

_SCALARS = GAIN_FIELDS + SQUARED_NORM_FIELDS
_HEAD = 1 + len(_SCALARS) + 2


def _extras(evaluated: bool, scalars: np.ndarray, gram_row: np.ndarray, gram_rhs: np.ndarray,
            state_power_W: np.ndarray, state_force_N: np.ndarray) -> np.ndarray:
    """The extras layout above for K iterates at once: (K, E) from the scalars (K, 8, in
    ``_SCALARS`` order), the Anderson parts (K, r) and (K, q) and the states (K, M) each."""
    K = scalars.shape[0]
    lengths = np.tile([float(gram_row.shape[1]), float(gram_rhs.shape[1])], (K, 1))
    return np.concatenate([np.full((K, 1), float(evaluated)), scalars, lengths, gram_row,
                           gram_rhs, state_power_W, state_force_N], axis=1)


def _columns(e: np.ndarray, r: int, q: int, M: int) -> dict[str, np.ndarray]:
    """The fields of extras rows ``e`` (K, E) with Anderson parts of r and q values (views)."""
    n_gain, k = len(GAIN_FIELDS), _HEAD + r + q
    return {"gains": e[:, 1:1 + n_gain], "squared_norms": e[:, 1 + n_gain:1 + len(_SCALARS)],
            "gram_row": e[:, _HEAD:_HEAD + r], "gram_rhs": e[:, _HEAD + r:k],
            "state_power_W": e[:, k:k + M], "state_force_N": e[:, k + M:k + 2 * M]}


def iterate_to_bus(it: LocalIterate, time_s: float, ct: np.ndarray | None) -> AdmmIterate:
    """Pack a local iterate; ``ct`` are the iterate's commands (None before the first solve)."""
    M = it.state_power_W.size
    zeros = np.zeros(M)
    row = lambda v: np.asarray(v, dtype=float)[None, :]  # noqa: E731
    extras = _extras(it.evaluated, row([getattr(it, n) for n in _SCALARS]), row(it.gram_row),
                     row(it.gram_rhs), row(it.state_power_W), row(it.state_force_N))[0]
    return AdmmIterate(
        step=it.step, iteration=max(it.iteration, 0) if not it.evaluated else it.iteration,
        time_s=time_s, turbine=it.turbine,
        power_W=it.power_W if it.evaluated else zeros,
        mean_force_N=it.mean_force_N if it.evaluated else zeros,
        ct=zeros if ct is None else np.asarray(ct, dtype=float), extras=extras)


def iterate_from_bus(msg: AdmmIterate) -> tuple[LocalIterate, np.ndarray | None]:
    """Unpack; returns the ADMM iterate and its commands (None for a start-of-step iterate).

    Raises ValueError if ``extras`` does not have the layout above (the caller counts and drops).
    """
    e = np.asarray(msg.extras, dtype=float)
    M = msg.power_W.size
    if e.size < _HEAD:
        raise ValueError(f"ADMM iterate extras too short ({e.size} < {_HEAD})")
    evaluated = bool(e[0] == 1.0)
    if e[0] not in (0.0, 1.0):
        raise ValueError("ADMM iterate 'evaluated' flag is not 0 or 1")
    n_row, n_rhs = e[_HEAD - 2], e[_HEAD - 1]
    if not (float(n_row).is_integer() and float(n_rhs).is_integer() and n_row >= 0 and n_rhs >= 0):
        raise ValueError("ADMM iterate Anderson lengths are not counts")
    n_row, n_rhs = int(n_row), int(n_rhs)
    if e.size != _HEAD + n_row + n_rhs + 2 * M:
        raise ValueError(f"ADMM iterate extras have {e.size} values, layout needs "
                         f"{_HEAD + n_row + n_rhs + 2 * M}")
    c = {name: v[0].copy() for name, v in _columns(e[None, :], n_row, n_rhs, M).items()}
    nan = np.full(M, np.nan)
    it = LocalIterate(
        step=msg.step, iteration=msg.iteration if evaluated else -1, turbine=msg.turbine,
        evaluated=evaluated,
        power_W=np.array(msg.power_W) if evaluated else nan,
        mean_force_N=np.array(msg.mean_force_N) if evaluated else nan.copy(),
        state_power_W=c["state_power_W"], state_force_N=c["state_force_N"],
        gram_row=c["gram_row"], gram_rhs=c["gram_rhs"],
        **dict(zip(_SCALARS, np.concatenate([c["gains"], c["squared_norms"]]).tolist(),
                   strict=True)))
    return it, (np.array(msg.ct) if evaluated else None)


def broadcast_to_bus(b: Broadcast, time_s: float) -> AdmmBroadcast:
    return AdmmBroadcast(step=b.step, iteration=b.iteration, time_s=time_s, done=b.done,
                         restart=b.restart, select_iteration=b.select_iteration,
                         price=b.price, mean_force_N=b.mean_force_N, mix=b.mix)


def broadcast_from_bus(msg: AdmmBroadcast) -> Broadcast:
    return Broadcast(step=msg.step, iteration=msg.iteration, price=np.array(msg.price),
                     mean_force_N=np.array(msg.mean_force_N), mix=np.array(msg.mix),
                     restart=msg.restart, done=msg.done, select_iteration=msg.select_iteration)


def pack_iterates(host: int, items: list[AdmmIterate]) -> HostIterates:
    """K agents' iterates of one (step, iteration) as one HostIterates of host ``host``."""
    if not items:
        raise ValueError("pack_iterates: no iterates to pack")
    first = items[0]
    for m in items:
        if (m.step, m.iteration) != (first.step, first.iteration):
            raise ValueError(f"pack_iterates: iterate of turbine {m.turbine} is of step "
                             f"{m.step}/iteration {m.iteration}, the batch of "
                             f"{first.step}/{first.iteration}")
    return HostIterates(
        step=first.step, iteration=first.iteration, time_s=first.time_s, turbine=host,
        turbines=np.array([m.turbine for m in items], dtype=float),
        power_W=np.concatenate([m.power_W for m in items]),
        mean_force_N=np.concatenate([m.mean_force_N for m in items]),
        ct=np.concatenate([m.ct for m in items]),
        extras_len=np.array([m.extras.size for m in items], dtype=float),
        extras=np.concatenate([m.extras for m in items]))


def block_to_host(host: int, block: IterateBlock, rows: list[int], time_s: float
                  ) -> HostIterates:
    """Rows ``rows`` of a batch's iterates as one HostIterates of host ``host``: the layout
    :func:`pack_iterates` gives the same iterates packed one by one, built from the block's
    arrays at once."""
    if not rows:
        raise ValueError("block_to_host: no rows to send")
    idx = np.asarray(rows, dtype=int)
    K = idx.size
    extras = _extras(True, np.concatenate([block.gains[idx], block.squared_norms[idx]], axis=1),
                     block.gram_row[idx], block.gram_rhs[idx], block.state_power_W[idx],
                     block.state_force_N[idx])
    return HostIterates(
        step=block.step, iteration=block.iteration, time_s=time_s, turbine=host,
        turbines=block.turbines[idx].astype(float),
        power_W=block.power_W[idx].ravel(), mean_force_N=block.mean_force_N[idx].ravel(),
        ct=block.ct[idx].ravel(), extras_len=np.full(K, float(extras.shape[1])),
        extras=extras.ravel())


def _check_host_layout(msg: HostIterates, horizon: int) -> tuple[int, np.ndarray]:
    """K and the extras' end offsets (K,) of a HostIterates; ValueError if its blocks do not
    fit together (K distinct turbines, K·M values per array, extras of the announced
    lengths)."""
    # (array methods and a set of K ids: this runs on every host message of every iteration,
    # where numpy's np.all/np.unique wrappers cost more than the checks themselves)
    turbines = np.asarray(msg.turbines)
    K, M = turbines.size, int(horizon)
    lengths = np.asarray(msg.extras_len)
    if K == 0:
        raise ValueError("host iterates: no turbines")
    if (turbines % 1.0).any() or len(set(turbines.tolist())) != K:
        raise ValueError("host iterates: turbine ids are not distinct integers")
    if lengths.size != K or (lengths % 1.0).any():
        raise ValueError("host iterates: extras lengths are not K counts")
    for name in ("power_W", "mean_force_N", "ct"):
        if getattr(msg, name).size != K * M:
            raise ValueError(f"host iterates: {name} has {getattr(msg, name).size} values "
                             f"(K·M = {K * M})")
    ends = np.cumsum(lengths).astype(int)
    if ends[-1] != msg.extras.size:
        raise ValueError(f"host iterates: extras have {msg.extras.size} values, lengths say "
                         f"{ends[-1]}")
    return K, ends


def unpack_iterates(msg: HostIterates, horizon: int) -> list[AdmmIterate]:
    """The agents' iterates of a HostIterates; ValueError if the blocks do not fit together
    (K turbines, K·M values per array, extras of the announced lengths)."""
    K, ends = _check_host_layout(msg, horizon)
    M = int(horizon)
    turbines = np.asarray(msg.turbines)
    P, F, C = (np.asarray(getattr(msg, n)).reshape(K, M) for n in ("power_W", "mean_force_N",
                                                                  "ct"))
    starts = ends - np.asarray(msg.extras_len).astype(int)
    return [AdmmIterate(step=msg.step, iteration=msg.iteration, time_s=msg.time_s,
                        turbine=int(turbines[j]), power_W=P[j], mean_force_N=F[j], ct=C[j],
                        extras=msg.extras[starts[j]:ends[j]]) for j in range(K)]


def block_from_bus(msg: AdmmIterate) -> IterateBlock:
    """One agent's iterate as a block of one row (:func:`iterate_from_bus` checks it)."""
    it, ct = iterate_from_bus(msg)
    return IterateBlock.of_iterates([it], [ct])


def blocks_from_host(msg: HostIterates, horizon: int
                     ) -> tuple[list[IterateBlock], list[tuple[LocalIterate, np.ndarray | None]]]:
    """The ADMM iterates of a HostIterates as blocks (one per (evaluated, Anderson length)
    group; a host's batch gives one), and those that fit no block (Anderson parts of two
    lengths, parsed as :func:`iterate_from_bus` does: no honest agent sends them). When every
    agent's extras have one length (the usual case: the agents of a step keep the same
    Anderson memory) the layout is checked once for the whole (K, E) block and parsed as
    arrays — no per-agent objects. ValueError as :func:`iterate_from_bus`."""
    K, _ = _check_host_layout(msg, horizon)
    lengths = np.asarray(msg.extras_len)
    M = int(horizon)
    one_by_one = lambda: _group([iterate_from_bus(m)  # noqa: E731
                                 for m in unpack_iterates(msg, horizon)])
    if (lengths != lengths[0]).any():
        return one_by_one()
    E = int(lengths[0])
    e = np.asarray(msg.extras, dtype=float).reshape(K, E)
    if E < _HEAD:
        raise ValueError(f"ADMM iterate extras too short ({E} < {_HEAD})")
    flags = e[:, 0]
    if ((flags != 0.0) & (flags != 1.0)).any():
        raise ValueError("ADMM iterate 'evaluated' flag is not 0 or 1")
    n_row, n_rhs = e[:, _HEAD - 2], e[:, _HEAD - 1]
    if (flags != flags[0]).any() or (n_row != n_row[0]).any() or (n_rhs != n_row[0]).any() \
            or n_row[0] < 0 or not float(n_row[0]).is_integer():
        return one_by_one()
    r = int(n_row[0])
    if E != _HEAD + 2 * r + 2 * M:
        raise ValueError(f"ADMM iterate extras have {E} values, layout needs "
                         f"{_HEAD + 2 * r + 2 * M}")
    evaluated = bool(flags[0] == 1.0)
    shaped = lambda name: np.asarray(getattr(msg, name), dtype=float).reshape(K, M)  # noqa: E731
    nan = np.full((K, M), np.nan)
    return [IterateBlock(
        step=msg.step, iteration=msg.iteration if evaluated else -1,
        turbines=np.asarray(msg.turbines).astype(int),
        power_W=shaped("power_W") if evaluated else nan,
        mean_force_N=shaped("mean_force_N") if evaluated else nan,
        ct=shaped("ct") if evaluated else nan, evaluated=evaluated,
        **_columns(e, r, r, M))], []


def _group(parsed: list[tuple[LocalIterate, np.ndarray | None]]
           ) -> tuple[list[IterateBlock], list[tuple[LocalIterate, np.ndarray | None]]]:
    """Iterates parsed one by one, as blocks of one (evaluated, Anderson length) each; those
    whose two Anderson parts differ in length fit no block and come back as they are."""
    groups: dict[tuple[bool, int], list[tuple[LocalIterate, np.ndarray | None]]] = {}
    odd = []
    for it, ct in parsed:
        if it.gram_row.size != it.gram_rhs.size:
            odd.append((it, ct))
        else:
            groups.setdefault((it.evaluated, it.gram_row.size), []).append((it, ct))
    return [IterateBlock.of_iterates([it for it, _ in members], [ct for _, ct in members])
            for members in groups.values()], odd
