"""Hostile input: seeded mutations of valid encodings against ``decode`` and a live Endpoint.

Payloads are made from one valid encoding of every kind by bit flips, byte overwrites,
truncation, trailing bytes, oversizing past the hard cap, NaN/±inf/out-of-bound floats, and
targeted header edits (version, kind, flags, turbine, step, iteration, time, array count,
array lengths), plus random garbage. The oracle is :func:`decode` itself run offline: the
live receiver must accept exactly the payloads that decode and count every other one as bad,
by key — while good messages interleaved with the garbage keep arriving.
"""

from __future__ import annotations

import dataclasses
import struct
import time
from collections import Counter
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from bus_samples import LIMITS, assert_same, sample_messages

from wfdmpc.bus import BadMessage, FarmKeys, Kind, Message, decode, encode
from wfdmpc.bus.codec import HEADER, MAX_PAYLOAD_BYTES
from wfdmpc.bus.endpoint import MAX_TEXT_BYTES, Endpoint, Received, TextReceived
from wfdmpc.bus.schema import RowBlock
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

SEED = 20240607
N_PAYLOADS = 5000
N_OVERSIZED = 4  # 1 MiB each: enough to exercise the cap without flooding the link
GOOD_EVERY = 25  # one known-good message after this many hostile ones
KEYS = FarmKeys("fuzz")
WAIT_S = 30.0  # bound for the whole live run on a shared machine (no timing assertion)
SAMPLES = sample_messages()
TOPIC_OF_KIND = {kind: kind.name.lower() for kind in Kind}
# Header field offsets (see wfdmpc.bus.codec: <4s H B B i q i d H).
OFF_VERSION, OFF_KIND, OFF_FLAGS, OFF_TURBINE = 4, 6, 7, 8
OFF_STEP, OFF_ITERATION, OFF_TIME, OFF_COUNT = 12, 20, 24, 32

Mutator = Callable[[np.random.Generator, bytes], bytes]


def _key(kind: Kind, msg: object) -> str:
    topic = TOPIC_OF_KIND[kind]
    if topic in ("measurement", "setpoint", "step_data", "admm_iterate", "host_iterates",
                 "host_measurements", "host_setpoints", "host_step_data"):
        return KEYS.topic_key(topic, int(msg.turbine))
    return KEYS.topic_key(topic)


def _set(fmt: str, offset: int, value: object) -> Mutator:
    def mutate(_: np.random.Generator, raw: bytes) -> bytes:
        out = bytearray(raw)
        struct.pack_into(fmt, out, offset, value)
        return bytes(out)
    return mutate


def _pick(fmt: str, offset: int, values: list) -> Mutator:
    def mutate(rng: np.random.Generator, raw: bytes) -> bytes:
        return _set(fmt, offset, values[int(rng.integers(len(values)))])(rng, raw)
    return mutate


def _flip_bits(rng: np.random.Generator, raw: bytes) -> bytes:
    out = bytearray(raw)
    for _ in range(int(rng.integers(1, 4))):
        i = int(rng.integers(len(out)))
        out[i] ^= 1 << int(rng.integers(8))
    return bytes(out)


def _overwrite_byte(rng: np.random.Generator, raw: bytes) -> bytes:
    out = bytearray(raw)
    out[int(rng.integers(len(out)))] = int(rng.integers(256))
    return bytes(out)


def _truncate(rng: np.random.Generator, raw: bytes) -> bytes:
    return raw[:int(rng.integers(len(raw)))]


def _trailing(rng: np.random.Generator, raw: bytes) -> bytes:
    return raw + rng.bytes(int(rng.integers(1, 64)))


def _bad_float(rng: np.random.Generator, raw: bytes) -> bytes:
    """NaN, ±inf or an out-of-bound value in one float slot of the data block."""
    start = HEADER.size + 4 * struct.unpack_from("<H", raw, OFF_COUNT)[0]
    n_slots = (len(raw) - start) // 8
    if n_slots <= 0:  # already mangled: no data block left to poison
        return _flip_bits(rng, raw)
    value = [np.nan, np.inf, -np.inf, 1e300, -1e300, 5e-324, -0.0][int(rng.integers(7))]
    return _set("<d", start + 8 * int(rng.integers(n_slots)), value)(rng, raw)


def _array_length(rng: np.random.Generator, raw: bytes) -> bytes:
    n_arrays = min(struct.unpack_from("<H", raw, OFF_COUNT)[0], (len(raw) - HEADER.size) // 4)
    if n_arrays <= 0:
        return _flip_bits(rng, raw)
    offset = HEADER.size + 4 * int(rng.integers(n_arrays))
    value = [0, 1, 5, 7, 2**31, 2**32 - 1][int(rng.integers(6))]
    return _set("<I", offset, value)(rng, raw)


def _garbage(rng: np.random.Generator, raw: bytes) -> bytes:
    return rng.bytes(int(rng.integers(0, 2 * len(raw) + 1)))


MUTATORS: dict[str, Mutator] = {
    "flip_bits": _flip_bits,
    "overwrite_byte": _overwrite_byte,
    "truncate": _truncate,
    "trailing": _trailing,
    "bad_float": _bad_float,
    "array_length": _array_length,
    "garbage": _garbage,
    "version": _pick("<H", OFF_VERSION, [0, 2, 255, 65535]),
    "kind": _pick("<B", OFF_KIND, [0, *[k.value for k in Kind], 9, 200, 255]),
    "flags": _pick("<B", OFF_FLAGS, [1, 2, 128, 255]),
    "turbine": _pick("<i", OFF_TURBINE, [-2, -1, 0, 1, LIMITS.n_turbines - 1,
                                         LIMITS.n_turbines, 2**31 - 1, -(2**31)]),
    "step": _pick("<q", OFF_STEP, [-1, 0, 2**53, 2**53 + 1, 2**63 - 1, -(2**63)]),
    "iteration": _pick("<i", OFF_ITERATION, [-1, 0, 1, 2**31 - 1, -(2**31)]),
    "time": _pick("<d", OFF_TIME, [np.nan, np.inf, -np.inf, 1e9, 1e9 + 1, -1e10, -0.0]),
    "count": _pick("<H", OFF_COUNT, [0, 1, 2, 3, 4, 9, 65535]),
}


def _oversized(rng: np.random.Generator, raw: bytes) -> bytes:
    return raw + rng.bytes(MAX_PAYLOAD_BYTES + 1 - len(raw) + int(rng.integers(64)))


def hostile_payloads(seed: int, n: int) -> list[tuple[Kind, str, bytes]]:
    """``n`` (kind of the base message, mutator name, payload) triples, reproducible."""
    rng = np.random.default_rng(seed)
    bases = {kind: encode(msg, LIMITS) for kind, msg in SAMPLES.items()}
    kinds = list(bases)
    names = list(MUTATORS)
    out: list[tuple[Kind, str, bytes]] = []
    for i in range(n):
        kind = kinds[int(rng.integers(len(kinds)))]
        raw = bases[kind]
        if i % (n // N_OVERSIZED) == 0:
            out.append((kind, "oversized", _oversized(rng, raw)))
            continue
        # One to three stacked mutations: deep damage as well as single-field edits.
        used = []
        for _ in range(int(rng.integers(1, 4))):
            if len(raw) < HEADER.size:  # a previous mutation cut the header: stop here
                break
            name = names[int(rng.integers(len(names)))]
            raw = MUTATORS[name](rng, raw)
            used.append(name)
        out.append((kind, "+".join(used), raw))
    return out


def _decode_or_bad(payload: bytes, expect: Kind | None) -> Message | BadMessage:
    try:
        return decode(payload, LIMITS, expect)
    except BadMessage as err:
        return err


def _received_or_bad(payload: bytes, kind: Kind, key_turbine: int | None
                     ) -> Message | BadMessage:
    """What an endpoint makes of ``payload`` on a key of ``key_turbine``, in its order: the
    decoded message, or the bad code it counts (the key's turbine or host must be the
    message's; a row block must fit together as its rows: code ``rows``)."""
    result = _decode_or_bad(payload, kind)
    if not isinstance(result, BadMessage) and key_turbine is not None \
            and getattr(result, "turbine", key_turbine) != key_turbine:
        return BadMessage("turbine", "payload of another turbine than the key's")
    if isinstance(result, RowBlock):
        try:
            rows = result.rows()
        except ValueError as err:
            return BadMessage("rows", str(err))
        if any(not 0 <= row.turbine < LIMITS.n_turbines for row in rows):
            return BadMessage("turbine", "a row's turbine outside the farm")
    return result


PAYLOADS = hostile_payloads(SEED, N_PAYLOADS)


# ---- (a) decode directly -----------------------------------------------------------------------
def test_decode_returns_a_valid_message_or_raises_badmessage_only() -> None:
    codes: Counter[str] = Counter()
    n_valid = 0
    for kind, how, payload in PAYLOADS:
        for expect in (None, kind):
            try:
                msg = decode(payload, LIMITS, expect)
            except BadMessage as err:
                codes[err.code] += 1
                continue
            except Exception as err:  # the property under test: nothing else escapes
                pytest.fail(f"{how}: decode raised {err!r} for {payload[:64].hex()}")
            # An accepted payload is a real message: encode (same checks) takes it back and
            # it survives the round trip (bytes may differ: -0.0 in a bool field reads False).
            n_valid += 1
            assert_same(msg, decode(encode(msg, LIMITS), LIMITS))
    assert n_valid + sum(codes.values()) == 2 * N_PAYLOADS
    # The corpus reaches every check of the codec, so no check goes untested here.
    assert set(codes) == {"size", "magic", "version", "kind", "flags", "turbine", "step",
                          "iteration", "time", "count", "length", "nonfinite", "bounds"}
    assert codes["size"] >= N_OVERSIZED


def test_the_corpus_is_mostly_hostile_but_not_only() -> None:
    """A sanity check on the generator: it must not be all-valid or trivially all-garbage."""
    valid = sum(isinstance(_decode_or_bad(p, k), Message) for k, _, p in PAYLOADS)
    assert 0 < valid < N_PAYLOADS // 4
    assert hostile_payloads(SEED, 50) == hostile_payloads(SEED, 50)  # seeded


# ---- (b) a live Endpoint over real Zenoh sessions ----------------------------------------------
@pytest.fixture
def pair() -> Iterator[tuple[Endpoint, Endpoint]]:
    port = free_loopback_port()
    receiver = sender = None
    try:
        receiver = Endpoint(BusSettings.hub(port), KEYS, "aggregator", "main", LIMITS,
                            watch_liveliness=False)
        sender = Endpoint(BusSettings.spoke(port), KEYS, "tool", "fuzzer", LIMITS,
                          watch_liveliness=False)
        yield receiver, sender
    finally:
        if sender is not None:
            sender.close()
        if receiver is not None:
            receiver.close()


def _text_payloads(rng: np.random.Generator, n: int) -> list[bytes]:
    good = b"step 3: converged in 41 iterations"
    out = []
    for i in range(n):
        choice = i % 4
        if choice == 0:
            out.append(_flip_bits(rng, good))  # often not UTF-8 any more
        elif choice == 1:
            out.append(b"\xff\xfe" + rng.bytes(int(rng.integers(40))))
        elif choice == 2:
            out.append(good * (MAX_TEXT_BYTES // len(good) + 1))  # over the text cap
        else:
            out.append(good + b"\xc3")  # truncated multi-byte sequence
    return out


def test_endpoint_counts_every_bad_message_and_keeps_delivering_good_ones(
        pair: tuple[Endpoint, Endpoint]) -> None:
    receiver, sender = pair
    for kind in Kind:
        receiver.subscribe(KEYS.topic_all(TOPIC_OF_KIND[kind]), kind)
    receiver.subscribe_text(KEYS.logs())
    log_key = KEYS.log("agent", 2)
    for kind, msg in SAMPLES.items():
        assert sender.wait_subscribers(_key(kind, msg), WAIT_S)
    assert sender.wait_subscribers(log_key, WAIT_S)

    expect_ok: Counter[str] = Counter()
    expect_bad: Counter[tuple[str, str]] = Counter()
    expect_text_bad: Counter[str] = Counter()
    good_steps: list[int] = []
    kinds = list(SAMPLES)
    for i, (kind, _, payload) in enumerate(PAYLOADS):
        key = _key(kind, SAMPLES[kind])
        # the offline oracle, as the receiving endpoint does it
        result = _received_or_bad(payload, kind, KEYS.parse(key).turbine)
        if isinstance(result, BadMessage):
            expect_bad[(key, result.code)] += 1
        else:
            expect_ok[key] += 1
        sender.publish_bytes(key, payload)
        if i % GOOD_EVERY == 0:  # a good message of a rotating kind, marked by its step
            good_kind = kinds[(i // GOOD_EVERY) % len(kinds)]
            step = 10_000_000 + i
            good = dataclasses.replace(SAMPLES[good_kind], step=step)
            sender.publish(_key(good_kind, good), good)
            expect_ok[_key(good_kind, good)] += 1
            good_steps.append(step)
    texts = _text_payloads(np.random.default_rng(SEED + 1), 200)
    for raw in texts:
        try:
            raw.decode("utf-8")
            ok = len(raw) <= MAX_TEXT_BYTES
        except UnicodeDecodeError:
            ok = False
        if ok:
            expect_ok[log_key] += 1
        else:
            expect_text_bad[log_key] += 1
        sender.publish_bytes(log_key, raw)

    n_expected = sum(expect_ok.values()) + sum(expect_bad.values()) + sum(
        expect_text_bad.values())
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        c = receiver.counters()
        if sum(c.received.values()) + c.n_bad >= n_expected:
            break
        time.sleep(0.02)
    c = receiver.counters()
    assert c.dropped_queue_full == 0
    assert dict(c.received) == dict(expect_ok)
    by_key_code = Counter({kc: n for kc, n in c.bad.items() if kc[0] != log_key})
    assert by_key_code == expect_bad
    text_bad = sum(n for (key, code), n in c.bad.items() if key == log_key)
    assert text_bad == expect_text_bad[log_key]
    assert all(code in ("text", "size") for (key, code) in c.bad if key == log_key)

    events = receiver.drain()
    marked = set(good_steps)  # (a mutated step could exceed 1e7 too: match the exact marks)
    block_rows = {_key(k, m): m.rows() for k, m in SAMPLES.items() if isinstance(m, RowBlock)}
    # a host's measurements or setpoints come as their rows, all at once: one entry per message
    seen_good = [(e.key, e.message.step) for e in events
                 if isinstance(e, Received) and e.message.step in marked
                 and (e.key not in block_rows or e.message.turbine == block_rows[e.key][0].turbine)]
    # All of them, none lost among the garbage, in order per key (Zenoh orders per key only:
    # a small express message may overtake a fragmented 1 MiB one on another key).
    assert sorted(step for _, step in seen_good) == good_steps
    for key in {k for k, _ in seen_good}:
        steps = [step for k, step in seen_good if k == key]
        assert steps == sorted(steps), key
    for e in events:
        if isinstance(e, Received) and e.message.step in marked:
            want = SAMPLES[e.message.KIND] if e.key not in block_rows else next(
                r for r in block_rows[e.key] if r.turbine == e.message.turbine)
            assert_same(dataclasses.replace(want, step=e.message.step), e.message)
        assert isinstance(e, Received | TextReceived)
    # and the receiver still works after the storm
    after = dataclasses.replace(SAMPLES[Kind.SETPOINT], step=42)
    sender.publish(_key(Kind.SETPOINT, after), after)
    event = receiver.recv(timeout_s=WAIT_S)
    assert isinstance(event, Received) and event.message.step == 42


def test_a_message_on_another_turbines_key_is_counted_bad(
        pair: tuple[Endpoint, Endpoint]) -> None:
    receiver, sender = pair
    receiver.subscribe(KEYS.setpoints(), Kind.SETPOINT)
    assert sender.wait_subscribers(KEYS.setpoint(1), WAIT_S)
    wrong = dataclasses.replace(SAMPLES[Kind.SETPOINT], turbine=2)
    sender.publish(KEYS.setpoint(1), wrong)  # a valid setpoint for turbine 2 on turbine 1's key
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        c = receiver.counters()
        if sum(c.received.values()) + c.n_bad >= 1:
            break
        time.sleep(0.02)
    assert receiver.counters().n_bad == 1
