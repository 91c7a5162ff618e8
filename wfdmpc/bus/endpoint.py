"""A process's connection to the bus: one Zenoh session for one role, with validated receive.

Usage (any role)::

    with Endpoint(settings, FarmKeys("demo"), "agent", 7, Limits(64, 10)) as bus:
        bus.subscribe(keys.measurement(7), Kind.MEASUREMENT)
        bus.subscribe(keys.admm_broadcast(), Kind.ADMM_BROADCAST)
        bus.publish(keys.admm_iterate(7), iterate)
        event = bus.recv(timeout_s=1.0)     # Received | TextReceived | Liveness | None

Subscriber callbacks run on Zenoh's threads. They only decode + validate and push into a
thread-safe queue: a bad payload is counted (per key and check) and dropped, never raised, and
no Zenoh call is ever made from a callback (docs/design.md §6). The role's main loop reads the queue
with :meth:`Endpoint.recv` / :meth:`Endpoint.drain`; liveliness changes of the other processes
(with history, so tokens that existed before we joined are reported too) come through the same
queue, so one blocking ``recv`` wakes on data and on a peer's death alike.

For tests, an :class:`~wfdmpc.bus.impairment.Impairment` (delay, loss with retransmission,
drop) can be put on everything this endpoint publishes; given none, the endpoint takes the one
in the environment variable ``WFDMPC_LINK_IMPAIRMENT`` if set (see :mod:`wfdmpc.bus.impairment`).

A session also receives its own publications on keys it subscribes to (Zenoh's default
origin); roles subscribe only to what others publish. Nothing here knows about ADMM or the
plant, except that a :class:`~wfdmpc.bus.schema.RowBlock` (an agent host's turbines'
measurements, or its agents' setpoints, in one message) is received as the per-turbine messages
it holds (``Received.key`` stays the block's key), so every role reads them one way. Always
close the endpoint (context manager): a session with callback subscribers that is not closed
keeps the process from exiting.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from wfdmpc.bus.codec import BadMessage, Limits, decode, encode
from wfdmpc.bus.impairment import DelayLine, Impairment
from wfdmpc.bus.keys import FarmKeys, check_chunk
from wfdmpc.bus.schema import Kind, Message, RowBlock
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config.base import UsageError

MAX_TEXT_BYTES = 64 * 1024  # log lines and result records


class BusConnectError(UsageError):
    """This process could not join the bus: the message names the endpoint and how to fix it."""


def connect_failure_message(settings: BusSettings, err: Exception) -> str:
    """One line naming the endpoint(s) that failed and how to start a router there."""
    detail = str(err).split(" at ", 1)[0].strip()  # Zenoh appends its Rust source location
    if settings.connect:
        eps = ", ".join(settings.connect)
        listen = settings.connect[0].replace("127.0.0.1", "0.0.0.0") if \
            settings.connect[0].startswith("tcp/") else settings.connect[0]
        return (f"cannot reach the Zenoh router at {eps} ({detail}); start one on that host "
                f"with 'wfdmpc router --listen {listen}', or pass --connect with the endpoint of "
                "a running router")
    return (f"cannot open a Zenoh session listening on {', '.join(settings.listen) or 'loopback'}"
            f" ({detail}); is the port already in use?")


@dataclass(frozen=True)
class Received:
    """A validated message; ``t_recv_s`` is ``time.monotonic()`` in the callback."""

    key: str
    message: Message
    t_recv_s: float


@dataclass(frozen=True)
class TextReceived:
    """A UTF-8 text payload from a log/result key."""

    key: str
    text: str
    t_recv_s: float


@dataclass(frozen=True)
class Liveness:
    """Another process's liveliness token appeared (``alive``) or disappeared (it died/left)."""

    key: str
    role: str
    ident: str
    alive: bool
    t_recv_s: float


Event = Received | TextReceived | Liveness


@dataclass
class BusCounters:
    """A snapshot of an endpoint's counters. ``bad`` counts by (key, BadMessage.code)."""

    sent: Counter[str] = field(default_factory=Counter)
    received: Counter[str] = field(default_factory=Counter)
    bad: Counter[tuple[str, str]] = field(default_factory=Counter)
    last_bad_reason: dict[str, str] = field(default_factory=dict)
    dropped_queue_full: int = 0
    liveliness_events: int = 0
    # link impairment (tests): messages discarded for good / delayed by a retransmission
    impairment_dropped: int = 0
    impairment_resent: int = 0
    # samples seen by count_traffic() subscribers (monitors), not decoded
    traffic: int = 0
    # the most routers and peers this session had a direct link to at once (a peer mesh
    # links every peer to every other; a client only to its router)
    router_links_peak: int = 0
    peer_links_peak: int = 0

    @property
    def n_bad(self) -> int:
        return sum(self.bad.values())


class Endpoint:
    """One role's Zenoh session: liveliness token, publishers, validated subscribers, queue.

    ``role``/``ident`` name this process (token ``…/alive/<role>/<ident>``); ``limits`` is
    what every received message is validated against. ``queue_size`` caps memory if the main
    loop stalls (overflowing events are counted and dropped). With ``watch_liveliness`` the
    endpoint reports other processes' tokens as :class:`Liveness` events. ``impairment``
    delays/loses/drops what this endpoint publishes (None: the one of ``WFDMPC_LINK_IMPAIRMENT``
    if set, else a perfect link).
    """

    def __init__(self, settings: BusSettings, keys: FarmKeys, role: str, ident: str | int,
                 limits: Limits, *, queue_size: int = 65_536, watch_liveliness: bool = True,
                 express: bool = True, impairment: Impairment | None = None,
                 announce: bool = True) -> None:
        import zenoh  # lazily: never import zenoh in a process that will fork

        self.keys = keys
        self.role = role
        self.ident = check_chunk(str(ident), "id")
        self.settings = settings
        self.limits = limits
        self.alive_key = keys.alive(role, self.ident)
        self._zenoh = zenoh
        self._express = express
        # SimpleQueue (C) hands events over about twice as fast as queue.Queue; the cap is
        # enforced by hand in _push (only callbacks put, so qsize() is exact enough).
        self._queue: queue.SimpleQueue[Event] = queue.SimpleQueue()
        self._queue_size = queue_size
        self._lock = threading.Lock()
        self._counters = BusCounters()
        self._alive: dict[str, tuple[str, str]] = {}
        self._linked: dict[str, set[str]] = {"router": set(), "peer": set()}  # zids now
        self._publishers: dict[tuple[str, bool], Any] = {}  # (key, express) -> publisher
        self._held: tuple[str, bytes] | None = None  # a burst's newest message (see burst())
        self._in_burst = False
        self._subscribers: list[Any] = []
        self._closed = False
        impairment = impairment if impairment is not None else Impairment.from_env()
        self._line: DelayLine | None = None
        try:
            self._session = zenoh.open(settings.to_zenoh())
        except zenoh.ZError as err:
            raise BusConnectError(connect_failure_message(settings, err)) from None
        self._token: Any = None  # the zenoh liveliness token once announced
        try:
            if announce:
                self.announce()
            if watch_liveliness:
                self._subscribers.append(self._session.liveliness().declare_subscriber(
                    keys.alive_all(), self._on_liveliness, history=True))
            self._subscribers.append(self._session.info.declare_transport_events_listener(
                self._on_transport, history=True))
            if impairment is not None and impairment.active:
                self._line = DelayLine(impairment, self.alive_key, _put)
        except BaseException:
            self._session.close()
            raise

    def declare_token(self, role: str, ident: str | int) -> Any:
        """Declare one more liveliness token ``…/alive/<role>/<ident>`` on this session and
        return it (``undeclare()`` withdraws it). An agent host holds one per agent, so every
        agent it runs is alive or dead on its own while they share the host's session."""
        self._check_open()
        key = self.keys.alive(role, check_chunk(str(ident), "id"))
        return self._session.liveliness().declare_token(key)

    def post(self, event: object) -> None:
        """Queue a local event (e.g. a command read from stdin) for this process's main loop,
        so one blocking :meth:`recv` wakes on bus traffic and local commands alike."""
        self._queue.put(event)  # type: ignore[arg-type]

    def announce(self) -> None:
        """Declare this process's liveliness token. A role that must not miss messages calls
        it after its subscriptions: both travel the same link in order, so whoever sees the
        token can rely on the subscriptions having reached the router."""
        if self._token is None:
            self._token = self._session.liveliness().declare_token(self.alive_key)

    # ---- sending -------------------------------------------------------------------------
    def _publisher(self, key: str, express: bool | None = None) -> Any:
        """The publisher of ``key`` (declared once); ``express``: not batched by Zenoh (None:
        this endpoint's default)."""
        express = self._express if express is None else express
        pub = self._publishers.get((key, express))
        if pub is None:
            self.keys.parse(key)  # only keys of this farm's key space
            pub = self._session.declare_publisher(
                key, congestion_control=self._zenoh.CongestionControl.BLOCK, express=express)
            self._publishers[(key, express)] = pub
        return pub

    @contextmanager
    def burst(self) -> Iterator[None]:
        """Publish what is put inside as one burst: batched by Zenoh, in order, the last message
        express (it flushes the batch). An express put is one write to the socket and one wake
        of Zenoh's sender: measured through a router (lean runtime), 64 express puts took 2.8–10
        ms of the publisher's time and 64 batched ones ending with an express one 0.3 ms, the
        last arriving 2 ms after the first put instead of 4–6 ms. Nested bursts are one."""
        if self._in_burst:
            yield
            return
        self._in_burst = True
        try:
            yield
        finally:
            self._in_burst = False
            held, self._held = self._held, None
            if held is not None and not self._closed:
                self._put(*held, express=None)

    def wait_subscribers(self, key: str, timeout_s: float) -> bool:
        """Block until some subscriber matches ``key`` (True) or ``timeout_s`` passes (False).

        Zenoh drops what is put before a subscription has propagated; a role that must not
        lose its first message (e.g. the first broadcast) waits here first.
        """
        pub = self._publisher(key)
        deadline = time.monotonic() + timeout_s
        while not pub.matching_status.matching:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)
        return True

    def publish(self, key: str, message: Message) -> None:
        """Encode (with full validation against ``limits``) and put ``message`` on ``key``."""
        self.publish_bytes(key, encode(message, self.limits))

    def publish_bytes(self, key: str, payload: bytes) -> None:
        """Put raw bytes on ``key`` (already-encoded messages; diagnostics and fault tests)."""
        if self._closed:
            raise RuntimeError("endpoint is closed")
        if self._in_burst:  # hold the newest: the one that ends the burst goes out express
            held, self._held = self._held, (key, payload)
            if held is not None:
                self._put(*held, express=False)
            return
        self._put(key, payload, express=None)

    def _put(self, key: str, payload: bytes, express: bool | None) -> None:
        pub = self._publisher(key, express)
        if self._line is None:
            pub.put(payload)
        elif not self._line.submit(pub, payload):
            with self._lock:
                self._counters.impairment_dropped += 1
        with self._lock:
            self._counters.sent[key] += 1

    def publish_text(self, key: str, text: str) -> None:
        """Put a UTF-8 text record (log line, JSON result) on a log/result key."""
        if self.keys.parse(key).topic not in ("log", "result"):
            raise ValueError(f"key {key!r}: text goes on log/result keys only")
        data = text.encode("utf-8")
        if len(data) > MAX_TEXT_BYTES:
            raise ValueError(f"text of {len(data)} bytes (allowed: ≤ {MAX_TEXT_BYTES})")
        self.publish_bytes(key, data)

    # ---- receiving -----------------------------------------------------------------------
    def subscribe(self, selector: str, kind: Kind) -> None:
        """Receive messages of ``kind`` on ``selector`` (a key or a wildcard of keys.py)."""
        self._check_open()
        self._subscribers.append(self._session.declare_subscriber(
            selector, lambda sample: self._on_sample(sample, kind)))

    def subscribe_text(self, selector: str) -> None:
        """Receive UTF-8 text records (log/result keys) on ``selector``."""
        self._check_open()
        self._subscribers.append(self._session.declare_subscriber(
            selector, lambda sample: self._on_sample(sample, None)))

    def count_traffic(self, selector: str) -> None:
        """Count every sample on ``selector`` without decoding or queueing it (a monitor's
        messages per second; read ``counters().traffic``)."""
        self._check_open()
        self._subscribers.append(self._session.declare_subscriber(selector, self._on_traffic))

    def recv(self, timeout_s: float | None = None) -> Event | None:
        """Next event; block up to ``timeout_s`` (None: forever, 0: poll). None on timeout."""
        try:
            if timeout_s is not None and timeout_s <= 0:
                return self._queue.get_nowait()
            return self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def drain(self, max_events: int | None = None) -> list[Event]:
        """Every event queued now (at most ``max_events``), without blocking."""
        out: list[Event] = []
        while max_events is None or len(out) < max_events:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                break
        return out

    def alive_peers(self) -> set[tuple[str, str]]:
        """(role, ident) of every other process whose token is live now."""
        with self._lock:
            return set(self._alive.values())

    def counters(self) -> BusCounters:
        """A copy of the counters (safe to read while callbacks run)."""
        with self._lock:
            c = self._counters
            return BusCounters(Counter(c.sent), Counter(c.received), Counter(c.bad),
                               dict(c.last_bad_reason), c.dropped_queue_full,
                               c.liveliness_events, c.impairment_dropped,
                               0 if self._line is None else self._line.resent,
                               traffic=c.traffic, router_links_peak=c.router_links_peak,
                               peer_links_peak=c.peer_links_peak)

    # ---- callbacks (Zenoh threads: no Zenoh calls, never raise) ---------------------------
    def _push(self, event: Event) -> None:
        if self._queue.qsize() >= self._queue_size:
            with self._lock:
                self._counters.dropped_queue_full += 1
            return
        self._queue.put(event)

    def _count_bad(self, key: str, code: str, reason: str) -> None:
        with self._lock:
            self._counters.bad[(key, code)] += 1
            self._counters.last_bad_reason[key] = reason

    def _on_sample(self, sample: Any, kind: Kind | None) -> None:
        key = "?"
        try:
            key = str(sample.key_expr)
            if self._closed:
                return
            if sample.kind != self._zenoh.SampleKind.PUT:
                self._count_bad(key, "delete", "DELETE sample on a data key")
                return
            payload = sample.payload.to_bytes()
            now = time.monotonic()
            if kind is None:
                if len(payload) > MAX_TEXT_BYTES:
                    raise BadMessage("size", f"text of {len(payload)} bytes")
                events: list[Event] = [TextReceived(key, payload.decode("utf-8"), now)]
            else:
                msg = decode(payload, self.limits, kind)
                self._check_key_turbine(key, msg)
                # a host's block is handed on as the per-turbine messages it holds (all queued
                # at once: the receiver wakes to the whole step)
                events = [Received(key, m, now) for m in self._rows(msg)]
            with self._lock:
                self._counters.received[key] += 1
            for event in events:
                self._push(event)
        except BadMessage as err:
            self._count_bad(key, err.code, err.reason)
        except UnicodeDecodeError as err:
            self._count_bad(key, "text", f"not UTF-8: {err}")
        except Exception as err:  # a bug here must not kill Zenoh's thread; count it instead
            self._count_bad(key, "internal", repr(err))

    def _rows(self, msg: Message) -> list[Message]:
        """``msg``, or the rows of a :class:`RowBlock` (BadMessage if they do not fit
        together or name a turbine outside the farm)."""
        if not isinstance(msg, RowBlock):
            return [msg]
        try:
            rows = msg.rows()
        except ValueError as err:
            raise BadMessage("rows", str(err)) from None
        n = self.limits.n_turbines
        if any(not 0 <= row.turbine < n for row in rows):
            raise BadMessage("turbine", f"{type(msg).__name__} of host {msg.turbine}: a row's "
                             f"turbine outside 0..{n - 1}")
        return rows

    def _check_key_turbine(self, key: str, msg: Message) -> None:
        """A per-turbine key carries only that turbine's messages (no cross-turbine spoofing)."""
        turbine = getattr(msg, "turbine", None)
        if turbine is None:
            return
        try:
            info = self.keys.parse(key)
        except ValueError:
            return
        if info.turbine is not None and info.turbine != turbine:
            raise BadMessage("turbine", f"message of turbine {turbine} on the key of turbine "
                             f"{info.turbine}")

    def _on_traffic(self, sample: Any) -> None:
        with self._lock:
            self._counters.traffic += 1

    def _on_transport(self, event: Any) -> None:
        """A direct link to another session opened or closed: the peaks in the counters."""
        try:
            t = event.transport
            whatami = t.whatami
            if whatami == self._zenoh.WhatAmI.ROUTER:
                kind = "router"
            elif whatami == self._zenoh.WhatAmI.PEER:
                kind = "peer"
            else:  # a client linked to this session (only routers and peers count)
                return
            with self._lock:
                linked = self._linked[kind]
                if event.kind == self._zenoh.SampleKind.PUT:
                    linked.add(str(t.zid))
                else:
                    linked.discard(str(t.zid))
                c = self._counters
                c.router_links_peak = max(c.router_links_peak, len(self._linked["router"]))
                c.peer_links_peak = max(c.peer_links_peak, len(self._linked["peer"]))
        except Exception as err:  # never raise on Zenoh's thread
            self._count_bad("@transport", "internal", repr(err))

    def _on_liveliness(self, sample: Any) -> None:
        key = "?"
        try:
            key = str(sample.key_expr)
            if self._closed or key == self.alive_key:
                return
            info = self.keys.parse(key)
            if info.topic != "alive" or info.role is None or info.ident is None:
                raise ValueError(f"not an alive key: {key}")
            alive = sample.kind == self._zenoh.SampleKind.PUT
            with self._lock:
                self._counters.liveliness_events += 1
                if alive:
                    self._alive[key] = (info.role, info.ident)
                else:
                    self._alive.pop(key, None)
            self._push(Liveness(key, info.role, info.ident, alive, time.monotonic()))
        except Exception as err:
            self._count_bad(key, "liveliness", repr(err))

    # ---- lifecycle -----------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("endpoint is closed")

    def close(self) -> None:
        """Undeclare token, subscribers and publishers, then close the session. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._line is not None:
            self._line.close()  # what is in flight still goes out, as TCP's queued bytes do
        try:
            # Token first, so the others see this process leave before anything else stops.
            for entity in [self._token, *self._subscribers, *self._publishers.values()]:
                try:
                    entity.undeclare()
                except Exception:  # keep closing the rest; the session close cleans up anyway
                    pass
        finally:
            self._subscribers.clear()
            self._publishers.clear()
            self._session.close()

    def __enter__(self) -> Endpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _put(publisher: Any, payload: bytes) -> None:
    publisher.put(payload)
