"""Two real Zenoh sessions in one process on loopback (peer mode, explicit endpoints, no
multicast scouting): every kind goes through, bad payloads are counted and dropped, the
subscriber keeps working, liveliness is reported with history."""

from __future__ import annotations

import dataclasses
import struct
import time
from collections.abc import Iterator

import numpy as np
import pytest
from bus_samples import LIMITS, assert_same, sample_messages

from wfdmpc.bus import FarmKeys, Kind, Setpoint, encode
from wfdmpc.bus.endpoint import Endpoint, Event, Liveness, Received, TextReceived
from wfdmpc.bus.schema import RowBlock
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

KEYS = FarmKeys("test-endpoint")
WAIT_S = 10.0  # generous: the machine is shared; nothing here is a timing assertion


def _key_for(kind: Kind, msg: object) -> str:
    topic = kind.name.lower()
    turbine = getattr(msg, "turbine", -1)
    if topic in ("measurement", "setpoint", "step_data", "admm_iterate", "host_iterates",
                 "host_measurements", "host_setpoints", "host_step_data"):
        return KEYS.topic_key(topic, turbine)
    return KEYS.topic_key(topic)


def _wait_for(bus: Endpoint, predicate, timeout_s: float = WAIT_S) -> list[Event]:
    """Collect events until one satisfies ``predicate``; fail after ``timeout_s``."""
    seen: list[Event] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        event = bus.recv(timeout_s=0.05)
        if event is None:
            continue
        seen.append(event)
        if predicate(event):
            return seen
    raise AssertionError(f"timed out; saw {seen!r}")


def _alive(role: str, ident: str, alive: bool = True):
    return lambda e: (isinstance(e, Liveness) and (e.role, e.ident, e.alive) == (role, ident,
                                                                               alive))


@pytest.fixture
def pair() -> Iterator[tuple[Endpoint, Endpoint]]:
    port = free_loopback_port()
    hub = spoke = None
    try:
        hub = Endpoint(BusSettings.hub(port), KEYS, "aggregator", "main", LIMITS)
        spoke = Endpoint(BusSettings.spoke(port), KEYS, "agent", 1, LIMITS)
        _wait_for(hub, _alive("agent", "1"))
        _wait_for(spoke, _alive("aggregator", "main"))
        yield hub, spoke
    finally:
        if spoke is not None:
            spoke.close()
        if hub is not None:
            hub.close()


@pytest.mark.parametrize("hub_sends", [False, True], ids=["spoke-to-hub", "hub-to-spoke"])
def test_every_kind_goes_through(pair: tuple[Endpoint, Endpoint], hub_sends: bool) -> None:
    hub, spoke = pair
    sender, receiver = (hub, spoke) if hub_sends else (spoke, hub)
    samples = sample_messages()
    for kind, msg in samples.items():
        receiver.subscribe(_key_for(kind, msg), kind)
    for kind, msg in samples.items():
        assert sender.wait_subscribers(_key_for(kind, msg), WAIT_S)
        sender.publish(_key_for(kind, msg), msg)
    # a host's measurements, setpoints or step data arrive as the per-turbine messages they
    # hold, in order
    blocks = {_key_for(k, m): samples.pop(k) for k, m in list(samples.items())
              if isinstance(m, RowBlock)}
    got: dict[Kind, Received] = {}
    rows: dict[str, list[Received]] = {key: [] for key in blocks}
    deadline = time.monotonic() + WAIT_S
    while (len(got) < len(samples) or sum(map(len, rows.values())) < 2 * len(blocks)) \
            and time.monotonic() < deadline:
        event = receiver.recv(0.05)
        if isinstance(event, Received) and event.key in blocks:
            rows[event.key].append(event)
        elif isinstance(event, Received):
            assert event.message.KIND not in got  # exactly once
            got[event.message.KIND] = event
    assert set(got) == set(samples)
    for kind, event in got.items():
        assert event.key == _key_for(kind, samples[kind])
        assert_same(samples[kind], event.message)
    assert len(blocks) == 3
    for key, block in blocks.items():
        assert [e.message.turbine for e in rows[key]] == [2, 3]
        for event, want in zip(rows[key], block.rows(), strict=True):
            assert_same(want, event.message)
        samples[block.KIND] = block
    counters = receiver.counters()
    assert counters.n_bad == 0
    assert sum(counters.received.values()) == len(samples)
    assert sum(sender.counters().sent.values()) == len(samples)


def test_bad_payloads_are_counted_and_dropped_and_good_ones_still_arrive(
        pair: tuple[Endpoint, Endpoint]) -> None:
    hub, spoke = pair
    key = KEYS.setpoint(2)
    hub.subscribe(KEYS.setpoints(), Kind.SETPOINT)
    assert spoke.wait_subscribers(key, WAIT_S)
    good = Setpoint(step=4, time_s=4.0, turbine=2, power_setpoint_W=2.5e6, ct_command=1.5)
    payload = encode(good, LIMITS)
    data_offset = 34 + 4 * 1
    nan = bytearray(payload)
    struct.pack_into("<d", nan, data_offset, float("nan"))
    wrong_turbine = encode(Setpoint(step=4, time_s=4.0, turbine=3, power_setpoint_W=1.0,
                                    ct_command=1.0), LIMITS)
    wrong_turbine = wrong_turbine[:8] + struct.pack("<i", 99) + wrong_turbine[12:]
    measurement = encode(sample_messages()[Kind.MEASUREMENT], LIMITS)
    bad = [(b"", "size"), (b"garbage!", "size"), (payload[:-3], "size"),
           (payload + b"x", "size"), (b"WFDN" + payload[4:], "magic"),
           (payload[:4] + b"\x09\x00" + payload[6:], "version"), (bytes(nan), "nonfinite"),
           (wrong_turbine, "turbine"), (measurement, "kind")]
    for raw, _ in bad:
        spoke.publish_bytes(key, raw)
    spoke.publish(key, good)
    events = _wait_for(hub, lambda e: isinstance(e, Received))
    received = [e for e in events if isinstance(e, Received)]
    assert len(received) == 1
    assert_same(good, received[0].message)
    counters = hub.counters()
    expected: dict[tuple[str, str], int] = {}
    for _, code in bad:
        expected[(key, code)] = expected.get((key, code), 0) + 1
    assert dict(counters.bad) == expected
    assert counters.received[key] == 1
    # and it keeps working afterwards
    later = Setpoint(step=5, time_s=5.0, turbine=2, power_setpoint_W=2.6e6, ct_command=1.6)
    spoke.publish(key, later)
    event = _wait_for(hub, lambda e: isinstance(e, Received))[-1]
    assert isinstance(event, Received) and event.message.step == 5


def test_text_records_on_log_keys(pair: tuple[Endpoint, Endpoint]) -> None:
    hub, spoke = pair
    hub.subscribe_text(KEYS.logs())
    key = KEYS.log("agent", 1)
    assert spoke.wait_subscribers(key, WAIT_S)
    spoke.publish_bytes(key, b"\xff\xfe not utf-8")
    spoke.publish_text(key, "step 3: converged in 41 iterations")
    event = _wait_for(hub, lambda e: isinstance(e, TextReceived))[-1]
    assert isinstance(event, TextReceived)
    assert event.text == "step 3: converged in 41 iterations" and event.key == key
    assert hub.counters().bad[(key, "text")] == 1
    with pytest.raises(ValueError, match="log/result"):
        spoke.publish_text(KEYS.reference(), "no")


def test_publish_refuses_keys_outside_the_farm_and_invalid_messages(
        pair: tuple[Endpoint, Endpoint]) -> None:
    _, spoke = pair
    with pytest.raises(ValueError, match="prefix"):
        spoke.publish_bytes("elsewhere/x", b"")
    bad = Setpoint(step=0, time_s=0.0, turbine=LIMITS.n_turbines, power_setpoint_W=1.0,
                   ct_command=1.0)
    with pytest.raises(ValueError, match="turbine"):
        spoke.publish(KEYS.setpoint(0), bad)


def test_liveliness_history_for_late_joiners_and_delete_on_close(
        pair: tuple[Endpoint, Endpoint]) -> None:
    hub, _ = pair
    port_settings = BusSettings.spoke(int(hub_port(hub)))
    late = Endpoint(port_settings, KEYS, "recorder", 0, LIMITS)
    try:
        events = _wait_for(late, lambda e: late.alive_peers() >= {("aggregator", "main"),
                                                                   ("agent", "1")})
        assert all(isinstance(e, Liveness) and e.alive for e in events)
        _wait_for(hub, _alive("recorder", "0"))
        assert hub.alive_peers() == {("agent", "1"), ("recorder", "0")}
    finally:
        late.close()
    _wait_for(hub, _alive("recorder", "0", alive=False))
    assert hub.alive_peers() == {("agent", "1")}
    late.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        late.publish_bytes(KEYS.control(), b"")


def hub_port(hub: Endpoint) -> str:
    """The port the hub listens on (from the settings it was opened with)."""
    return hub.settings.listen[0].rsplit(":", 1)[1]


def test_queue_overflow_is_counted_not_blocking(pair: tuple[Endpoint, Endpoint]) -> None:
    _, spoke = pair
    port = hub_port(pair[0])
    small = Endpoint(BusSettings.spoke(int(port)), KEYS, "recorder", 1, LIMITS, queue_size=3,
                     watch_liveliness=False)
    try:
        small.subscribe(KEYS.control(), Kind.CONTROL)
        assert spoke.wait_subscribers(KEYS.control(), WAIT_S)
        msg = sample_messages()[Kind.CONTROL]
        for _ in range(10):
            spoke.publish(KEYS.control(), msg)
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            c = small.counters()
            if sum(c.received.values()) == 10:
                break
            time.sleep(0.01)
        c = small.counters()
        assert sum(c.received.values()) == 10
        assert c.dropped_queue_full == 7
        assert len(small.drain()) == 3
        np.testing.assert_equal(small.recv(0), None)
    finally:
        small.close()


def test_a_burst_arrives_whole_and_in_order_and_is_counted(
        pair: tuple[Endpoint, Endpoint]) -> None:
    """Batched puts ending with an express one: every message arrives, in publishing order
    (setpoints of one turbine numbered by step), also when the burst's body raises."""
    hub, spoke = pair
    key = KEYS.setpoint(3)
    hub.subscribe(key, Kind.SETPOINT)
    assert spoke.wait_subscribers(key, WAIT_S)
    sent = [Setpoint(step=k, time_s=float(k), turbine=3, power_setpoint_W=1e6 + k,
                     ct_command=1.0) for k in range(40)]
    with spoke.burst():
        for msg in sent[:30]:
            spoke.publish(key, msg)
        with spoke.burst():  # nested: one burst
            spoke.publish(key, sent[30])
    with pytest.raises(RuntimeError), spoke.burst():
        for msg in sent[31:]:
            spoke.publish(key, msg)
        raise RuntimeError("the body fails after publishing: what it published still goes")
    got = _wait_for(hub, lambda e: isinstance(e, Received) and e.message.step == 39)
    steps = [e.message.step for e in got if isinstance(e, Received)]
    assert steps == list(range(40))
    assert spoke.counters().sent[key] == 40
    spoke.publish(key, sent[0])  # outside a burst: express again, alone
    again = _wait_for(hub, lambda e: isinstance(e, Received))
    assert [e.message.step for e in again if isinstance(e, Received)] == [0]


def test_a_host_measurement_block_that_does_not_fit_together_is_counted_and_dropped(
        pair: tuple[Endpoint, Endpoint]) -> None:
    """A HostMeasurements whose columns differ in length, or whose turbine ids repeat or are
    not integers, passes the codec's per-array checks but is no set of measurements: counted
    as ``rows`` and dropped whole; one with a row beyond the farm's N turbines, as
    ``turbine``; a good one after them arrives as its rows."""
    hub, spoke = pair
    good = sample_messages()[Kind.HOST_MEASUREMENTS]
    key = _key_for(Kind.HOST_MEASUREMENTS, good)
    hub.subscribe(key, Kind.HOST_MEASUREMENTS)
    assert spoke.wait_subscribers(key, WAIT_S)
    short = dataclasses.replace(good, power_W=good.power_W[:1])
    twice = dataclasses.replace(good, turbines=np.array([2.0, 2.0]))
    half = dataclasses.replace(good, turbines=np.array([2.0, 2.5]))
    beyond = dataclasses.replace(good, turbines=np.array([2.0, float(LIMITS.n_turbines)]))
    for bad in (short, twice, half, beyond):
        spoke.publish(key, bad)
    spoke.publish(key, good)
    events = _wait_for(hub, lambda e: isinstance(e, Received) and e.message.turbine == 3)
    rows = [e.message for e in events if isinstance(e, Received)]
    assert [m.turbine for m in rows] == [2, 3]
    for got, want in zip(rows, good.rows(), strict=True):
        assert_same(want, got)
    counters = hub.counters()
    assert dict(counters.bad) == {(key, "rows"): 3, (key, "turbine"): 1}
    assert counters.received[key] == 1


def test_the_counters_report_the_direct_links_a_peer_mesh_and_a_client_have() -> None:
    """Three peers that meet through a router link to each other directly (two peers each,
    one router); a client links to the router only."""
    import zenoh

    port = free_loopback_port()
    router = zenoh.open(BusSettings(mode="router", listen=(f"tcp/127.0.0.1:{port}",))
                        .to_zenoh())
    peers: list[Endpoint] = []
    client = None
    try:
        for i in range(3):
            peers.append(Endpoint(BusSettings.spoke(port), KEYS, "agent", i, LIMITS))
        client = Endpoint(BusSettings(mode="client", connect=(f"tcp/127.0.0.1:{port}",)),
                          KEYS, "tool", 0, LIMITS)
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and (any(
                p.counters().peer_links_peak < 2 for p in peers)
                or client.counters().router_links_peak < 1):
            time.sleep(0.05)
        for p in peers:
            c = p.counters()
            assert (c.router_links_peak, c.peer_links_peak, c.n_bad) == (1, 2, 0)
        c = client.counters()
        assert (c.router_links_peak, c.peer_links_peak, c.n_bad) == (1, 0, 0)
    finally:
        for e in [*peers, client]:
            if e is not None:
                e.close()
        router.close()
