"""Schema/codec: lossless round trip of every kind and refusal of every kind of corruption."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest
from bus_samples import HORIZON, LIMITS, N_TURBINES, assert_same, sample_messages

from wfdmpc.bus import codec, schema
from wfdmpc.bus.codec import HEADER, MAGIC, BadMessage, Limits, decode, encode
from wfdmpc.bus.schema import SPECS, Kind

SAMPLES = sample_messages()
KINDS = list(Kind)

# Header field offsets, written out independently of the codec's struct format.
OFF_MAGIC, OFF_VERSION, OFF_KIND, OFF_FLAGS, OFF_TURBINE = 0, 4, 6, 7, 8
OFF_STEP, OFF_ITER, OFF_TIME, OFF_NARR = 12, 20, 24, 32
HEADER_BYTES = 34


def _layout(payload: bytes) -> tuple[int, list[int]]:
    """(offset of the float data, array lengths) read straight from the bytes."""
    n = struct.unpack_from("<H", payload, OFF_NARR)[0]
    lengths = list(struct.unpack_from(f"<{n}I", payload, HEADER_BYTES))
    return HEADER_BYTES + 4 * n, lengths


def _patch(payload: bytes, offset: int, fmt: str, value: object) -> bytes:
    buf = bytearray(payload)
    struct.pack_into(fmt, buf, offset, value)
    return bytes(buf)


def _code(payload: bytes, limits: Limits = LIMITS, expect: Kind | None = None) -> str:
    with pytest.raises(BadMessage) as info:
        decode(payload, limits, expect)
    return info.value.code


def test_header_size_matches_the_documented_layout() -> None:
    assert HEADER.size == HEADER_BYTES


def test_samples_cover_every_kind() -> None:
    assert set(SAMPLES) == set(Kind) == set(SPECS)


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_round_trip_is_lossless_and_bytes_are_stable(kind: Kind) -> None:
    msg = SAMPLES[kind]
    payload = encode(msg, LIMITS)
    back = decode(payload, LIMITS, expect=kind)
    assert_same(msg, back)
    assert encode(back, LIMITS) == payload


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_wire_layout_read_independently(kind: Kind) -> None:
    """Size = header + 4·n + 8·Σlen, and every header field sits at its documented offset."""
    msg = SAMPLES[kind]
    spec = SPECS[kind]
    payload = encode(msg, LIMITS)
    data_off, lengths = _layout(payload)
    assert len(payload) == data_off + 8 * sum(lengths)
    assert payload[OFF_MAGIC:4] == b"WFDM"
    assert struct.unpack_from("<H", payload, OFF_VERSION)[0] == schema.SCHEMA_VERSION
    assert payload[OFF_KIND] == kind.value and payload[OFF_FLAGS] == 0
    assert struct.unpack_from("<i", payload, OFF_TURBINE)[0] == getattr(msg, "turbine", -1)
    assert struct.unpack_from("<q", payload, OFF_STEP)[0] == msg.step
    assert struct.unpack_from("<i", payload, OFF_ITER)[0] == getattr(msg, "iteration", 0)
    assert struct.unpack_from("<d", payload, OFF_TIME)[0] == msg.time_s
    # array 0 = the scalar fields in table order, then the named arrays
    assert lengths[0] == len(spec.scalars)
    scalars = struct.unpack_from(f"<{lengths[0]}d", payload, data_off)
    assert list(scalars) == [float(getattr(msg, s.name)) for s in spec.scalars]
    offset = data_off + 8 * lengths[0]
    for a, length in zip(spec.arrays, lengths[1:], strict=False):
        values = struct.unpack_from(f"<{length}d", payload, offset)
        np.testing.assert_array_equal(values, getattr(msg, a.name))
        offset += 8 * length


def test_decoded_arrays_are_read_only() -> None:
    back = decode(encode(SAMPLES[Kind.REFERENCE], LIMITS), LIMITS)
    with pytest.raises(ValueError):
        back.p_ref_W[0] = 0.0


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_every_truncation_is_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    for cut in range(len(payload)):
        assert _code(payload[:cut]) in ("size", "length", "count"), cut


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_oversized_payloads_are_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    assert _code(payload + b"\0") == "size"
    assert _code(payload + bytes(8)) == "size"  # a whole extra float is still trailing junk
    assert _code(payload + bytes(codec.MAX_PAYLOAD_BYTES)) == "size"


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_header_corruptions_are_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    spec = SPECS[kind]
    assert _code(b"XFDM" + payload[4:]) == "magic"
    assert _code(_patch(payload, OFF_VERSION, "<H", schema.SCHEMA_VERSION + 1)) == "version"
    assert _code(_patch(payload, OFF_VERSION, "<H", 0)) == "version"
    assert _code(_patch(payload, OFF_KIND, "<B", 0)) == "kind"
    assert _code(_patch(payload, OFF_KIND, "<B", 200)) == "kind"
    other = Kind.CONTROL if kind != Kind.CONTROL else Kind.MEASUREMENT
    assert _code(payload, expect=other) == "kind"
    assert _code(_patch(payload, OFF_FLAGS, "<B", 1)) == "flags"
    assert _code(_patch(payload, OFF_STEP, "<q", -1)) == "step"
    assert _code(_patch(payload, OFF_TIME, "<d", float("nan"))) == "time"
    assert _code(_patch(payload, OFF_TIME, "<d", float("inf"))) == "time"
    assert _code(_patch(payload, OFF_TIME, "<d", 2e9)) == "time"
    if spec.iteration:
        assert _code(_patch(payload, OFF_ITER, "<i", -1)) == "iteration"
    else:
        assert _code(_patch(payload, OFF_ITER, "<i", 1)) == "iteration"


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_bad_turbine_ids_are_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    spec = SPECS[kind]
    if spec.turbine == "none":
        bad = [0, 1, -2]
    else:
        bad = [N_TURBINES, N_TURBINES + 100, -2, -(2**31)]
        if spec.turbine == "required":
            bad.append(-1)
    for turbine in bad:
        assert _code(_patch(payload, OFF_TURBINE, "<i", turbine)) == "turbine", turbine
    # the same payload is fine for a larger farm but not a smaller one
    if spec.turbine != "none":
        t = struct.unpack_from("<i", payload, OFF_TURBINE)[0]
        if t >= 1:
            assert _code(payload, Limits(t, HORIZON)) == "turbine"
        if t >= 0:
            decode(payload, Limits(t + 1, HORIZON))


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_nan_and_inf_anywhere_in_the_data_are_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    data_off, lengths = _layout(payload)
    for j in range(sum(lengths)):
        for bad in (float("nan"), float("inf"), float("-inf")):
            assert _code(_patch(payload, data_off + 8 * j, "<d", bad)) == "nonfinite", (j, bad)


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.name)
def test_wrong_array_lengths_and_counts_are_refused(kind: Kind) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    _, lengths = _layout(payload)
    spec = SPECS[kind]
    for i in range(len(lengths)):
        for delta in (-1, 1):
            if lengths[i] + delta < 0:
                continue
            # an inconsistent length is refused, as a length or (if the length itself is
            # allowed, e.g. a shorter extras vector) as a size mismatch
            bad = _patch(payload, HEADER_BYTES + 4 * i, "<I", lengths[i] + delta)
            assert _code(bad) in ("length", "size"), (i, delta)
    # the horizon a receiver expects is enforced
    if any(a.length == "M" for a in spec.arrays):
        assert _code(payload, Limits(N_TURBINES, HORIZON + 1)) == "length"
    # array count
    assert _code(_patch(payload, OFF_NARR, "<H", len(lengths) + 20)) in ("count", "size")
    assert _code(_patch(payload, OFF_NARR, "<H", 0)) == "count"


BOUNDS_CASES = [
    (Kind.MEASUREMENT, "power_W", -1.0), (Kind.MEASUREMENT, "power_W", 1.5e9),
    (Kind.MEASUREMENT, "thrust_N", -0.5), (Kind.MEASUREMENT, "ct_applied", 10.5),
    (Kind.MEASUREMENT, "ct_command", -0.1), (Kind.MEASUREMENT, "U_disk_mps", 150.0),
    (Kind.SETPOINT, "power_setpoint_W", -3.0), (Kind.SETPOINT, "ct_command", 11.0),
    (Kind.REFERENCE, "f_Hz", -1.0), (Kind.REFERENCE, "dfdt_Hz_per_s", 1e3),
    (Kind.STEP_DATA, "U_mps", -2.0), (Kind.STEP_DATA, "ct_prev", 12.0),
    (Kind.ADMM_BROADCAST, "select_iteration", -3.0),
    (Kind.ADMM_BROADCAST, "restart", 0.5),
    (Kind.ADMM_BROADCAST, "done", 0.5), (Kind.ADMM_BROADCAST, "done", 2.0),
    (Kind.VERIFICATION, "primal_residual", -1e-9), (Kind.VERIFICATION, "converged", 0.25),
    (Kind.CONTROL, "command", 0.0), (Kind.CONTROL, "command", 2.5),
    (Kind.CONTROL, "command", 9.0),
]


@pytest.mark.parametrize(("kind", "name", "value"), BOUNDS_CASES,
                         ids=[f"{k.name}.{n}={v}" for k, n, v in BOUNDS_CASES])
def test_scalar_out_of_bounds_is_refused_naming_the_field(kind: Kind, name: str,
                                                          value: float) -> None:
    payload = encode(SAMPLES[kind], LIMITS)
    data_off, _ = _layout(payload)
    j = [s.name for s in SPECS[kind].scalars].index(name)
    bad = _patch(payload, data_off + 8 * j, "<d", value)
    with pytest.raises(BadMessage) as info:
        decode(bad, LIMITS)
    assert info.value.code == "bounds" and name in str(info.value)


@pytest.mark.parametrize(("kind", "name", "value"), [
    (Kind.REFERENCE, "p_ref_W", 2e11), (Kind.ADMM_ITERATE, "ct", 10.5),
    (Kind.ADMM_ITERATE, "power_W", -2e9), (Kind.ADMM_ITERATE, "extras", 1e21),
])
def test_array_out_of_bounds_is_refused(kind: Kind, name: str, value: float) -> None:
    msg = SAMPLES[kind]
    arr = np.array(getattr(msg, name), dtype=float)
    arr[-1] = value
    bad = dataclasses.replace(msg, **{name: arr})
    with pytest.raises(BadMessage, match=name):  # the sender is refused too
        encode(bad, LIMITS)
    good = encode(msg, LIMITS)
    data_off, lengths = _layout(good)
    spec = SPECS[kind]
    i = 1 + [a.name for a in spec.arrays].index(name)
    pos = data_off + 8 * (sum(lengths[:i + 1]) - 1)  # last element of array i
    assert _code(_patch(good, pos, "<d", value)) == "bounds"


def test_bounds_are_inclusive() -> None:
    edge = dataclasses.replace(SAMPLES[Kind.MEASUREMENT], power_W=0.0, ct_applied=10.0,
                               ct_command=0.0, U_disk_mps=100.0)
    assert_same(edge, decode(encode(edge, LIMITS), LIMITS))


def test_variable_length_mix_and_extras() -> None:
    bc = SAMPLES[Kind.ADMM_BROADCAST]
    for n in (0, schema.MAX_EXTRAS):
        msg = dataclasses.replace(bc, mix=np.arange(n, dtype=float))
        assert_same(msg, decode(encode(msg, LIMITS), LIMITS))
    with pytest.raises(BadMessage, match="mix"):
        encode(dataclasses.replace(bc, mix=np.zeros(schema.MAX_EXTRAS + 1)), LIMITS)
    it = SAMPLES[Kind.ADMM_ITERATE]
    for n in (0, schema.MAX_EXTRAS):
        msg = dataclasses.replace(it, extras=np.arange(n, dtype=float))
        assert_same(msg, decode(encode(msg, LIMITS), LIMITS))
    with pytest.raises(BadMessage, match="extras"):
        encode(dataclasses.replace(it, extras=np.zeros(schema.MAX_EXTRAS + 1)), LIMITS)


def test_encode_refuses_what_receivers_would_drop() -> None:
    meas = SAMPLES[Kind.MEASUREMENT]
    cases = {
        "turbine": dataclasses.replace(meas, turbine=N_TURBINES),
        "step": dataclasses.replace(meas, step=-1),
        "nonfinite": dataclasses.replace(meas, thrust_N=float("nan")),
        "bounds": dataclasses.replace(meas, ct_applied=-0.01),
    }
    for code, msg in cases.items():
        with pytest.raises(BadMessage) as info:
            encode(msg, LIMITS)
        assert info.value.code == code
    with pytest.raises(BadMessage) as info:
        encode(dataclasses.replace(meas, step=1.5), LIMITS)  # type: ignore[arg-type]
    assert info.value.code == "step"
    ref = SAMPLES[Kind.REFERENCE]
    with pytest.raises(BadMessage) as info:
        encode(dataclasses.replace(ref, p_ref_W=np.zeros((2, 3))), LIMITS)
    assert info.value.code == "length"
    with pytest.raises(BadMessage) as info:
        encode(dataclasses.replace(ref, p_ref_W=np.zeros(HORIZON - 1)), LIMITS)
    assert info.value.code == "length"
    with pytest.raises(BadMessage) as info:
        encode("not a message", LIMITS)  # type: ignore[arg-type]
    assert info.value.code == "type"


def test_random_corruption_never_escapes_as_another_exception() -> None:
    """Byte flips either fail validation with BadMessage or yield a message that re-encodes."""
    rng = np.random.default_rng(2024)
    payloads = [encode(m, LIMITS) for m in SAMPLES.values()]
    n_bad = 0
    for _ in range(3000):
        buf = bytearray(payloads[rng.integers(len(payloads))])
        for _ in range(rng.integers(1, 4)):
            buf[rng.integers(len(buf))] = rng.integers(256)
        try:
            msg = decode(bytes(buf), LIMITS)
        except BadMessage:
            n_bad += 1
            continue
        assert decode(encode(msg, LIMITS), LIMITS) is not None
    assert n_bad > 1000  # most flips hit a checked field


def test_limits_are_validated() -> None:
    with pytest.raises(ValueError, match="n_turbines"):
        Limits(0, 10)
    with pytest.raises(ValueError, match="horizon"):
        Limits(4, 0)


def test_peek_kind_and_schema_table() -> None:
    for kind, msg in SAMPLES.items():
        assert codec.peek_kind(encode(msg, LIMITS)) == kind
    assert codec.peek_kind(b"junk") is None
    assert codec.peek_kind(MAGIC + bytes(2) + b"\xff" + bytes(40)) is None
    table = schema.schema_table()
    for kind, spec in SPECS.items():
        assert kind.name in table
        for s in spec.scalars:
            assert s.name in table
        for a in spec.arrays:
            assert a.name in table
