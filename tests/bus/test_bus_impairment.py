"""Link impairment in the transport: two real Zenoh sessions on loopback, one impaired sender.

Delay: every message arrives at least ``delay_ms`` after it was published (a lower bound only;
nothing asserts how fast the machine is). Loss: every message still arrives (a reliable link
resends), in order, and at least as many arrive late by a retransmission timeout as the
sender resent. Drop: exactly the messages the sender discarded are missing, and their number
is inside binomial bounds. Order per key is kept across interleaved keys.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import pytest
from bus_samples import LIMITS

from wfdmpc.bus import FarmKeys, Kind
from wfdmpc.bus.endpoint import Endpoint, Liveness, Received
from wfdmpc.bus.impairment import IMPAIRMENT_ENV, DelayLine, Impairment
from wfdmpc.bus.schema import Command, Control, Measurement
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port
from wfdmpc.config import load_scenario, with_overrides

KEYS = FarmKeys("test-impair")
WAIT_S = 20.0  # generous bound for a shared machine; nothing asserts on speed
SIGMAS = 5.0  # binomial bounds: a correct implementation fails about once in 1.7 million runs


def _measurement(step: int, turbine: int) -> Measurement:
    return Measurement(step=step, time_s=float(step), turbine=turbine, power_W=1e6 + step,
                       thrust_N=2e5, ct_applied=1.5, ct_command=1.5, U_disk_mps=8.0,
                       ct_held=1.5)


@pytest.fixture
def hub() -> Iterator[tuple[Endpoint, int]]:
    port = free_loopback_port()
    with Endpoint(BusSettings.hub(port), KEYS, "plant", 0, LIMITS) as bus:
        bus.subscribe(KEYS.measurements(), Kind.MEASUREMENT)
        bus.subscribe(KEYS.control(), Kind.CONTROL)
        yield bus, port


def _sender(port: int, impairment: Impairment | None, ident: int = 1) -> Endpoint:
    return Endpoint(BusSettings.spoke(port), KEYS, "agent", ident, LIMITS,
                    impairment=impairment)


def _ready(sender: Endpoint, keys: list[str]) -> None:
    for key in keys:
        assert sender.wait_subscribers(key, WAIT_S), key


def _collect(receiver: Endpoint, n: int, quiet_s: float) -> list[Received]:
    """Received messages until ``n`` arrived, or nothing came for ``quiet_s``."""
    got: list[Received] = []
    deadline = time.monotonic() + WAIT_S
    last = time.monotonic()
    while len(got) < n and time.monotonic() < deadline and time.monotonic() - last < quiet_s:
        event = receiver.recv(timeout_s=0.05)
        if isinstance(event, Received):
            got.append(event)
            last = time.monotonic()
    return got


def _binomial_bounds(n: int, p: float) -> tuple[float, float]:
    mean, sd = n * p, math.sqrt(n * p * (1 - p))
    return mean - SIGMAS * sd, mean + SIGMAS * sd


def test_every_message_is_delayed_by_at_least_the_configured_delay(hub) -> None:
    receiver, port = hub
    delay_ms, n = 40.0, 30
    with _sender(port, Impairment(delay_ms=delay_ms)) as sender:
        key = KEYS.measurement(1)
        _ready(sender, [key])
        sent_at: dict[int, float] = {}
        for k in range(n):
            sent_at[k] = time.monotonic()
            sender.publish(key, _measurement(k, 1))
            time.sleep(0.005)
        got = _collect(receiver, n, quiet_s=5.0)
    assert sorted(e.message.step for e in got) == list(range(n))
    late_s = [e.t_recv_s - sent_at[e.message.step] for e in got]
    assert min(late_s) >= delay_ms / 1000.0, min(late_s)


def test_lost_transmissions_are_resent_all_arrive_in_order(hub) -> None:
    receiver, port = hub
    imp = Impairment(loss=0.3, retransmit_ms=60.0, seed=3)
    n = 200
    with _sender(port, imp) as sender:
        key = KEYS.measurement(2)
        _ready(sender, [key])
        sent_at = []
        for k in range(n):
            sent_at.append(time.monotonic())
            sender.publish(key, _measurement(k, 2))
        got = _collect(receiver, n, quiet_s=5.0)
        resent = sender.counters().impairment_resent
    steps = [e.message.step for e in got]
    assert steps == list(range(n))  # nothing lost, nothing reordered
    low, high = _binomial_bounds(n, imp.loss)
    assert low <= resent <= high, resent
    # a resent message arrives ≥ one retransmission timeout late (and holds back the next ones)
    late = sum(e.t_recv_s - sent_at[e.message.step] >= imp.retransmit_ms / 1000.0 for e in got)
    assert late >= resent


def test_dropped_messages_are_missing_in_binomial_bounds(hub) -> None:
    receiver, port = hub
    imp = Impairment(drop=0.2, seed=11)
    n = 500
    with _sender(port, imp) as sender:
        key = KEYS.measurement(3)
        _ready(sender, [key])
        for k in range(n):
            sender.publish(key, _measurement(k, 3))
        got = _collect(receiver, n, quiet_s=2.0)
        counters = sender.counters()
    missing = n - len(got)
    assert missing == counters.impairment_dropped  # exactly the discarded ones are gone
    assert counters.sent[key] == n
    low, high = _binomial_bounds(n, imp.drop)
    assert low <= missing <= high, missing
    steps = [e.message.step for e in got]
    assert steps == sorted(steps)


def test_order_per_key_is_kept_across_interleaved_keys(hub) -> None:
    receiver, port = hub
    imp = Impairment(delay_ms=5.0, loss=0.2, retransmit_ms=30.0, seed=5)
    n = 60
    keys = [KEYS.measurement(0), KEYS.measurement(1), KEYS.control()]
    with _sender(port, imp) as sender:
        _ready(sender, keys)
        for k in range(n):
            sender.publish(keys[0], _measurement(k, 0))
            sender.publish(keys[1], _measurement(k, 1))
            sender.publish(keys[2], Control(step=k, time_s=float(k), command=Command.STEP))
        got = _collect(receiver, 3 * n, quiet_s=5.0)
    for key in keys:
        assert [e.message.step for e in got if e.key == key] == list(range(n)), key


def test_the_environment_impairs_an_endpoint_given_none(hub, monkeypatch) -> None:
    receiver, port = hub
    monkeypatch.setenv(IMPAIRMENT_ENV, '{"drop": 1.0}')
    n = 20
    with _sender(port, None) as sender:
        key = KEYS.measurement(1)
        _ready(sender, [key])
        for k in range(n):
            sender.publish(key, _measurement(k, 1))
        assert sender.counters().impairment_dropped == n
    with _sender(port, None, ident=2) as other:  # ... and its liveliness is untouched
        deadline = time.monotonic() + WAIT_S
        seen = False
        while not seen and time.monotonic() < deadline:
            e = receiver.recv(timeout_s=0.05)
            seen = isinstance(e, Liveness) and e.ident == "2" and e.alive
        assert seen
        assert other.counters().impairment_dropped == 0
    assert _collect(receiver, 1, quiet_s=0.5) == []


def test_draws_are_seeded_per_seed_and_name() -> None:
    def pattern(seed: int, name: str) -> list[int]:
        sent: list[int] = []
        line = DelayLine(Impairment(drop=0.5, delay_ms=1.0, seed=seed), name,
                         lambda _target, payload: sent.append(int(payload)))
        kept = [k for k in range(200) if line.submit(None, str(k).encode())]
        line.close()
        assert sent == kept  # the line delivers exactly what it kept, in order
        return kept

    assert pattern(1, "a") == pattern(1, "a")
    assert pattern(1, "a") != pattern(2, "a")
    assert pattern(1, "a") != pattern(1, "b")


def test_scenario_fields_and_bad_values() -> None:
    base = load_scenario("wfsim-9turb")
    assert Impairment.from_config(base.distributed) is None  # default: a perfect link
    sc = with_overrides(base, ["distributed.link_delay_ms=20.0", "distributed.link_loss=0.05"])
    assert Impairment.from_config(sc.distributed) == Impairment(delay_ms=20.0, loss=0.05)
    for kwargs, name in [({"delay_ms": -1.0}, "delay_ms"), ({"loss": 1.0}, "loss"),
                         ({"retransmit_ms": 0.0}, "retransmit_ms"), ({"drop": 1.5}, "drop"),
                         ({"seed": -1}, "seed"), ({"delay_ms": float("nan")}, "delay_ms")]:
        with pytest.raises(ValueError, match=f"impairment.{name}"):
            Impairment(**kwargs)
    with pytest.raises(ValueError, match="unknown keys"):
        Impairment.from_env({IMPAIRMENT_ENV: '{"delay": 3}'})
    assert Impairment.from_env({}) is None
    assert Impairment.from_env(Impairment(delay_ms=3.0).to_env()) == Impairment(delay_ms=3.0)
