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

from wfdmpc.admm.messages import Broadcast, LocalIterate
from wfdmpc.bus.schema import AdmmBroadcast, AdmmIterate

# ``select_iteration`` of a broadcast that re-opens the step: an agent left the ADMM mid-step, so
# the live agents start the step again (same data, same warm start) over the new live set.
RESTART_STEP = -2

_SCALARS = ("gain_power_W", "price_gain", "residual_sq", "dual_sq", "x_sq", "z_sq",
            "dual_var_sq", "fixed_point_sq")
_HEAD = 1 + len(_SCALARS) + 2


def iterate_to_bus(it: LocalIterate, time_s: float, ct: np.ndarray | None) -> AdmmIterate:
    """Pack a local iterate; ``ct`` are the iterate's commands (None before the first solve)."""
    M = it.state_power_W.size
    zeros = np.zeros(M)
    extras = np.concatenate([
        [float(it.evaluated)], [float(getattr(it, n)) for n in _SCALARS],
        [it.gram_row.size, it.gram_rhs.size], it.gram_row, it.gram_rhs,
        it.state_power_W, it.state_force_N])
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
    k = _HEAD
    row, rhs = e[k:k + n_row], e[k + n_row:k + n_row + n_rhs]
    k += n_row + n_rhs
    nan = np.full(M, np.nan)
    it = LocalIterate(
        step=msg.step, iteration=msg.iteration if evaluated else -1, turbine=msg.turbine,
        evaluated=evaluated,
        power_W=np.array(msg.power_W) if evaluated else nan,
        mean_force_N=np.array(msg.mean_force_N) if evaluated else nan.copy(),
        state_power_W=e[k:k + M].copy(), state_force_N=e[k + M:k + 2 * M].copy(),
        gram_row=row.copy(), gram_rhs=rhs.copy(),
        **{n: float(v) for n, v in zip(_SCALARS, e[1:1 + len(_SCALARS)], strict=True)})
    return it, (np.array(msg.ct) if evaluated else None)


def broadcast_to_bus(b: Broadcast, time_s: float) -> AdmmBroadcast:
    return AdmmBroadcast(step=b.step, iteration=b.iteration, time_s=time_s, done=b.done,
                         restart=b.restart, select_iteration=b.select_iteration,
                         price=b.price, mean_force_N=b.mean_force_N, mix=b.mix)


def broadcast_from_bus(msg: AdmmBroadcast) -> Broadcast:
    return Broadcast(step=msg.step, iteration=msg.iteration, price=np.array(msg.price),
                     mean_force_N=np.array(msg.mean_force_N), mix=np.array(msg.mix),
                     restart=msg.restart, done=msg.done, select_iteration=msg.select_iteration)
