"""Encode and validate-decode bus messages (layout and bounds: :data:`wfdmpc.bus.schema.SPECS`).

Wire format, little-endian::

    header  34 bytes  4s magic b"WFDM" | u16 version | u8 kind | u8 flags (0) | i32 turbine
                      | i64 step | i32 iteration | f64 time_s | u16 n_arrays
    lengths 4·n bytes u32 per array (array 0 = the kind's scalar fields)
    data    8·Σlen    float64 arrays back to back

:func:`decode` checks, in this order and before building anything: total size against the
hard cap, magic, version, kind (and the kind the subscriber expects), flags, turbine id against
N, step, iteration, time, array count, every array length against the horizon M, total size
against the header, NaN/inf, then each field's physical bounds. Any failure raises
:class:`BadMessage` whose ``code`` names the check. :func:`encode` runs the same checks, so a
sender cannot put a message on the bus that receivers would drop.
"""

from __future__ import annotations

import itertools
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from wfdmpc.bus.schema import (
    ITERATION_MAX,
    KIND_OF_CLASS,
    SCHEMA_VERSION,
    SPECS,
    STEP_MAX,
    TIME_BOUND_S,
    ArraySpec,
    Command,
    Kind,
    KindSpec,
    Message,
)

MAGIC = b"WFDM"
HEADER = struct.Struct("<4sHBBiqidH")
MAX_PAYLOAD_BYTES = 1 << 20  # refuse anything bigger before parsing (largest real one: a few KiB)
MAX_HORIZON = 10_000

# BadMessage.code values, one per check.
CODES = ("size", "magic", "version", "kind", "flags", "turbine", "step", "iteration", "time",
         "count", "length", "nonfinite", "bounds", "type")


class BadMessage(ValueError):
    """A payload (or a message to send) failed validation. ``code`` is one of :data:`CODES`."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(f"bad message ({code}): {reason}")
        self.code = code
        self.reason = reason


@dataclass(frozen=True)
class Limits:
    """What a receiver knows of the deployment: turbine count N and horizon M."""

    n_turbines: int
    horizon: int

    def __post_init__(self) -> None:
        for name, value, hi in (("n_turbines", self.n_turbines, 1 << 20),
                                ("horizon", self.horizon, MAX_HORIZON)):
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= hi:
                raise ValueError(f"{name} = {value!r} is out of range (allowed: 1..{hi})")


# Validated layouts: (kind, array lengths, horizon) -> (lo, hi, start offsets) over the whole
# float block, so a known layout skips the length checks and one vectorised comparison checks
# finiteness and bounds together (NaN fails both comparisons, ±inf one). Layouts are few
# (lengths are pinned by M); the cache is capped anyway.
_Layout = tuple[np.ndarray, np.ndarray, tuple[int, ...]]
_LAYOUTS: dict[tuple[Kind, tuple[int, ...], int | None], _Layout] = {}
_MAX_LAYOUTS = 512


def _layout(kind: Kind, spec: KindSpec, lengths: tuple[int, ...],
            limits: Limits | None) -> _Layout:
    """(lo, hi, start offsets) of a layout after checking its lengths; starts end with the total."""
    key = (kind, lengths, limits.horizon if limits is not None else None)
    hit = _LAYOUTS.get(key)
    if hit is not None:
        return hit
    _check_lengths(kind, spec, lengths, limits)
    lo = [s.lo for s in spec.scalars]
    hi = [s.hi for s in spec.scalars]
    for a, length in zip(_array_specs(spec, len(lengths)), lengths[1:], strict=True):
        lo += [a.lo] * length
        hi += [a.hi] * length
    starts = (0, *itertools.accumulate(lengths))
    entry = (np.array(lo), np.array(hi), starts)
    if len(_LAYOUTS) < _MAX_LAYOUTS:
        _LAYOUTS[key] = entry
    return entry


def _as_int(value: Any, what: str, code: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise BadMessage(code, f"{what} = {value!r} must be an integer")
    return int(value)


def _check_header(kind: Kind, spec: KindSpec, turbine: int, step: int, iteration: int,
                  time_s: float, limits: Limits | None) -> None:
    n = limits.n_turbines if limits is not None else None
    if spec.turbine == "none":
        if turbine != -1:
            raise BadMessage("turbine", f"{kind.name}: turbine = {turbine} (allowed: −1)")
    elif not (turbine == -1 and spec.turbine == "optional"):
        upper = f"{n - 1}" if n is not None else "N-1"
        if turbine < 0 or (n is not None and turbine >= n):
            allowed = f"0..{upper}" + (" or −1" if spec.turbine == "optional" else "")
            raise BadMessage("turbine", f"{kind.name}: turbine = {turbine} (allowed: {allowed})")
    if not 0 <= step <= STEP_MAX:
        raise BadMessage("step", f"{kind.name}: step = {step} (allowed: 0..{STEP_MAX})")
    if spec.iteration:
        if not 0 <= iteration <= ITERATION_MAX:
            raise BadMessage("iteration", f"{kind.name}: iteration = {iteration} "
                             f"(allowed: 0..{ITERATION_MAX})")
    elif iteration != 0:
        raise BadMessage("iteration", f"{kind.name}: iteration = {iteration} (allowed: 0)")
    if not (math.isfinite(time_s) and abs(time_s) <= TIME_BOUND_S):
        raise BadMessage("time", f"{kind.name}: time_s = {time_s} "
                         f"(allowed: finite, |time_s| ≤ {TIME_BOUND_S:g} s)")


def _check_count(kind: Kind, spec: KindSpec, n_arrays: int) -> None:
    expected = 1 + len(spec.arrays)
    if n_arrays != expected:
        raise BadMessage("count", f"{kind.name}: {n_arrays} arrays (allowed: {expected})")


def _array_specs(spec: KindSpec, n_arrays: int) -> list[ArraySpec]:
    """Spec of arrays 1.. (array 0 is the scalars)."""
    del n_arrays  # checked by _check_count
    return list(spec.arrays)


def _check_lengths(kind: Kind, spec: KindSpec, lengths: tuple[int, ...],
                   limits: Limits | None) -> None:
    if lengths[0] != len(spec.scalars):
        raise BadMessage("length", f"{kind.name}: scalar array has length {lengths[0]} "
                         f"(allowed: {len(spec.scalars)})")
    horizon = limits.horizon if limits is not None else None
    for a, length in zip(_array_specs(spec, len(lengths)), lengths[1:], strict=True):
        if a.length == "M":
            if horizon is None:  # encoding without limits: all M-arrays must agree
                horizon = length
            if length != horizon or not 1 <= length <= MAX_HORIZON:
                raise BadMessage("length", f"{kind.name}.{a.name}: length {length} "
                                 f"(allowed: M = {horizon})")
        elif not a.length[0] <= length <= a.length[1]:
            raise BadMessage("length", f"{kind.name}.{a.name}: length {length} "
                             f"(allowed: {a.length[0]}..{a.length[1]})")


def _check_values(kind: Kind, spec: KindSpec, data: np.ndarray, layout: _Layout
                  ) -> list[np.ndarray]:
    """Check finiteness and bounds of the float block; return it split into arrays."""
    lo, hi, starts = layout
    parts = [data[a:b] for a, b in itertools.pairwise(starts)]
    if bool(np.logical_and(data >= lo, data <= hi).all()):
        return parts
    # Slow path only for bad messages: name the first offending field.
    names = [s.name for s in spec.scalars]
    arrays = _array_specs(spec, len(parts))
    if not np.isfinite(data).all():
        bad = next(i for i, p in enumerate(parts) if not np.isfinite(p).all())
        where = ("scalar " + names[int(np.flatnonzero(~np.isfinite(parts[0]))[0])]
                 if bad == 0 else arrays[bad - 1].name)
        raise BadMessage("nonfinite", f"{kind.name}.{where}: NaN or inf")
    j = int(np.flatnonzero((data < lo) | (data > hi))[0])
    i = int(np.searchsorted(starts, j, side="right")) - 1
    field = spec.scalars[j] if i == 0 else arrays[i - 1]
    raise BadMessage("bounds", f"{kind.name}.{field.name} has {data[j]!r} "
                     f"(allowed: [{field.lo:g}, {field.hi:g}] {field.unit})".rstrip())


def _convert_scalar(kind: Kind, name: str, convert: str, value: float) -> Any:
    if convert == "float":
        return float(value)
    if value != math.floor(value):
        raise BadMessage("bounds", f"{kind.name}.{name} = {value!r} must be an integer")
    if convert == "bool":
        return bool(value)
    if convert == "command":
        try:
            return Command(int(value))
        except ValueError:
            raise BadMessage("bounds", f"{kind.name}.{name} = {value!r} is not a command "
                             f"(allowed: {', '.join(f'{c.value}={c.name}' for c in Command)})"
                             ) from None
    return int(value)


def encode(msg: Message, limits: Limits | None = None) -> bytes:
    """Bytes of ``msg`` after the same checks :func:`decode` applies (N, M only if ``limits``)."""
    kind = KIND_OF_CLASS.get(type(msg))
    if kind is None:
        raise BadMessage("type", f"cannot encode a {type(msg).__name__}")
    spec = SPECS[kind]
    turbine = _as_int(getattr(msg, "turbine", -1), "turbine", "turbine")
    step = _as_int(msg.step, "step", "step")
    iteration = _as_int(getattr(msg, "iteration", 0), "iteration", "iteration")
    time_s = float(msg.time_s)
    _check_header(kind, spec, turbine, step, iteration, time_s, limits)
    parts = [np.array([float(getattr(msg, s.name)) for s in spec.scalars], dtype="<f8")]
    for a in spec.arrays:
        parts.append(np.ascontiguousarray(getattr(msg, a.name), dtype="<f8"))
    for p in parts:
        if p.ndim != 1:
            raise BadMessage("length", f"{kind.name}: arrays must be 1-D; got shape {p.shape}")
    _check_count(kind, spec, len(parts))
    layout = _layout(kind, spec, tuple(p.size for p in parts), limits)
    data = np.concatenate(parts)
    _check_values(kind, spec, data, layout)
    head = HEADER.pack(MAGIC, SCHEMA_VERSION, kind.value, 0, turbine, step, iteration, time_s,
                       len(parts))
    lengths = np.diff(layout[2]).astype("<u4").tobytes()
    payload = b"".join((head, lengths, data.tobytes()))
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise BadMessage("size", f"{kind.name}: {len(payload)} bytes (allowed: "
                         f"≤ {MAX_PAYLOAD_BYTES})")
    return payload


def peek_kind(payload: bytes) -> Kind | None:
    """The kind code of a payload if its header is readable and known, else None (no checks)."""
    if len(payload) < HEADER.size or payload[:4] != MAGIC:
        return None
    try:
        return Kind(payload[6])
    except ValueError:
        return None


def decode(payload: bytes | bytearray | memoryview, limits: Limits,
           expect: Kind | None = None) -> Message:
    """Validate ``payload`` completely and return the message; raise :class:`BadMessage`.

    ``expect``: the kind the caller subscribed for (another kind is refused). The arrays of the
    result are read-only float64 views of ``payload``.
    """
    size = len(payload)
    if size > MAX_PAYLOAD_BYTES:
        raise BadMessage("size", f"payload of {size} bytes (allowed: ≤ {MAX_PAYLOAD_BYTES})")
    if size < HEADER.size:
        raise BadMessage("size", f"truncated: {size} bytes, the header alone is {HEADER.size}")
    magic, version, code, flags, turbine, step, iteration, time_s, n_arrays = \
        HEADER.unpack_from(payload, 0)
    if magic != MAGIC:
        raise BadMessage("magic", f"magic {magic!r} (allowed: {MAGIC!r})")
    if version != SCHEMA_VERSION:
        raise BadMessage("version", f"schema version {version} (allowed: {SCHEMA_VERSION})")
    try:
        kind = Kind(code)
    except ValueError:
        raise BadMessage("kind", f"unknown kind code {code} (allowed: "
                         f"{', '.join(f'{k.value}={k.name}' for k in Kind)})") from None
    if expect is not None and kind != expect:
        raise BadMessage("kind", f"got {kind.name} where {expect.name} was expected")
    if flags != 0:
        raise BadMessage("flags", f"{kind.name}: flags = {flags} (allowed: 0 in v1)")
    spec = SPECS[kind]
    _check_header(kind, spec, turbine, step, iteration, time_s, limits)
    _check_count(kind, spec, n_arrays)
    offset = HEADER.size + 4 * n_arrays
    if size < offset:
        raise BadMessage("size", f"{kind.name}: truncated in the array lengths "
                         f"({size} < {offset} bytes)")
    lengths = struct.unpack_from(f"<{n_arrays}I", payload, HEADER.size)
    layout = _layout(kind, spec, lengths, limits)
    n_values = layout[2][-1]
    expected = offset + 8 * n_values
    if size != expected:
        what = "truncated" if size < expected else "oversized (trailing bytes)"
        raise BadMessage("size", f"{kind.name}: {what}: {size} bytes, header says {expected}")
    data = np.frombuffer(payload, dtype="<f8", count=n_values, offset=offset)
    parts = _check_values(kind, spec, data, layout)
    fields: dict[str, Any] = {"step": step, "time_s": time_s}
    if spec.turbine != "none":
        fields["turbine"] = turbine
    if spec.iteration:
        fields["iteration"] = iteration
    for s, value in zip(spec.scalars, parts[0].tolist(), strict=True):
        fields[s.name] = _convert_scalar(kind, s.name, s.convert, value)
    for a, values in zip(spec.arrays, parts[1:], strict=False):
        fields[a.name] = values
    return spec.cls(**fields)
