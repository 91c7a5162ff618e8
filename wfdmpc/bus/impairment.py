"""Link impairment injected in the transport, for tests: delay, loss with retransmission, drop.

Zenoh links are reliable (TCP/TLS). A packet lost on the wire is not lost to the application:
it arrives late, after the sender's retransmission timeout, and everything sent after it on
the same link waits behind it (head-of-line blocking). :class:`DelayLine` models one
session's outgoing link that way, for every message :meth:`Endpoint.publish` puts:

* each message is delayed by ``delay_ms``;
* each transmission is lost with probability ``loss``; a lost one is resent after
  ``retransmit_ms`` and may be lost again, so it arrives ``k · retransmit_ms`` later with
  k ~ Geometric(1 - loss) - 1 retransmissions;
* with probability ``drop`` a message is discarded for good (robustness tests only: a
  reliable link never does this);
* delivery is in order: a message never overtakes an earlier one of the same session, so
  the order per key is kept too (what one TCP link does).

Draws come from a :class:`random.Random` seeded with (``seed``, the endpoint's name): runs
are reproducible and every process has its own stream. The delayed messages are put by one
timer thread per endpoint, never by a Zenoh callback (docs/design.md §6).

Where the impairment comes from: a scenario's ``[distributed] link_*`` fields
(:meth:`Impairment.from_config`), or, per process, the environment variable
:data:`IMPAIRMENT_ENV` holding a JSON object of :class:`Impairment` fields — the transport
substitute of ``tc netem`` on one host (:meth:`Impairment.from_env`).
"""

from __future__ import annotations

import collections
import json
import math
import os
import random
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

IMPAIRMENT_ENV = "WFDMPC_LINK_IMPAIRMENT"
MAX_DELAY_MS = 10_000.0
MAX_LOSS = 0.9  # the expected number of transmissions 1/(1 - loss) stays finite and small
MAX_RETRANSMIT_MS = 60_000.0
TCP_MIN_RTO_MS = 200.0  # Linux's TCP_RTO_MIN: the retransmission timeout on a fast LAN
CLOSE_WAIT_S = 10.0  # close() waits this long at most for the messages still in flight


@dataclass(frozen=True)
class Impairment:
    """One session's outgoing link: ``delay_ms`` (ms, 0..10000), ``loss`` (probability of
    losing one transmission, 0..0.9), ``retransmit_ms`` (ms after which a lost transmission is
    resent, 1..60000), ``drop`` (probability of discarding a message for good, 0..1),
    ``seed`` (≥ 0)."""

    delay_ms: float = 0.0
    loss: float = 0.0
    retransmit_ms: float = TCP_MIN_RTO_MS
    drop: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name, low, high in (("delay_ms", 0.0, MAX_DELAY_MS), ("loss", 0.0, MAX_LOSS),
                                ("retransmit_ms", 1.0, MAX_RETRANSMIT_MS), ("drop", 0.0, 1.0)):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, int | float)
                    or not math.isfinite(value) or not low <= value <= high):
                raise ValueError(f"impairment.{name} = {value!r} is out of range "
                                 f"(allowed: {low:g}..{high:g})")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"impairment.seed = {self.seed!r} is out of range "
                             "(allowed: an integer ≥ 0)")

    @property
    def active(self) -> bool:
        """False when the link is perfect (then no timer thread is started at all)."""
        return self.delay_ms > 0 or self.loss > 0 or self.drop > 0

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], what: str = "impairment") -> Impairment:
        valid = {f.name for f in fields(cls)}
        unknown = set(data) - valid
        if unknown:
            raise ValueError(f"{what}: unknown keys {sorted(unknown)} "
                             f"(allowed: {', '.join(sorted(valid))})")
        return cls(**data)

    @classmethod
    def from_config(cls, cfg: Any) -> Impairment | None:
        """From a scenario's ``[distributed]`` section (``link_delay_ms``, ``link_loss``,
        ``link_retransmit_ms``, ``link_drop``, ``link_seed``); None when it is a perfect link."""
        imp = cls(delay_ms=float(cfg.link_delay_ms), loss=float(cfg.link_loss),
                  retransmit_ms=float(cfg.link_retransmit_ms), drop=float(cfg.link_drop),
                  seed=int(cfg.link_seed))
        return imp if imp.active else None

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Impairment | None:
        """From :data:`IMPAIRMENT_ENV` (a JSON object of fields); None when unset or perfect."""
        text = (os.environ if environ is None else environ).get(IMPAIRMENT_ENV, "").strip()
        if not text:
            return None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"{IMPAIRMENT_ENV}: not JSON ({err})") from None
        if not isinstance(data, dict):
            raise ValueError(f"{IMPAIRMENT_ENV}: expected a JSON object of impairment fields")
        imp = cls.from_dict(data, IMPAIRMENT_ENV)
        return imp if imp.active else None

    def to_env(self) -> dict[str, str]:
        """``{IMPAIRMENT_ENV: json}``: the environment that gives a process this impairment."""
        return {IMPAIRMENT_ENV: json.dumps(asdict(self))}

    def latency_s(self, rng: random.Random) -> float | None:
        """Extra latency of one message in s (delay + retransmissions), None if dropped."""
        if self.drop > 0 and rng.random() < self.drop:
            return None
        resent = 0
        while self.loss > 0 and rng.random() < self.loss:
            resent += 1
        return (self.delay_ms + resent * self.retransmit_ms) / 1000.0


class DelayLine:
    """An in-order delay line: ``submit(target, payload)`` now, ``send(target, payload)`` later.

    ``send`` runs on this line's own thread. ``dropped`` and ``resent`` count the messages the
    impairment discarded and those delayed by at least one retransmission.
    """

    def __init__(self, impairment: Impairment, name: str,
                 send: Callable[[Any, bytes], None]) -> None:
        if not impairment.active:
            raise ValueError("DelayLine: the impairment is a perfect link (nothing to do)")
        self.impairment = impairment
        self._rng = random.Random(f"{impairment.seed}/{name}")
        self._send = send
        self._queue: collections.deque[tuple[float, Any, bytes]] = collections.deque()
        self._cond = threading.Condition()
        self._last_due_s = 0.0
        self._closing = False
        self.dropped = 0
        self.resent = 0
        self.send_errors = 0
        self._thread = threading.Thread(target=self._run, name=f"delayline:{name}", daemon=True)
        self._thread.start()

    def submit(self, target: Any, payload: bytes) -> bool:
        """Queue ``payload`` for ``target``; False if the impairment dropped it."""
        with self._cond:
            if self._closing:
                raise RuntimeError("delay line is closed")
            latency_s = self.impairment.latency_s(self._rng)
            if latency_s is None:
                self.dropped += 1
                return False
            if latency_s > self.impairment.delay_ms / 1000.0:
                self.resent += 1
            # in order: wait behind every earlier message (head-of-line blocking)
            due_s = max(time.monotonic() + latency_s, self._last_due_s)
            self._last_due_s = due_s
            self._queue.append((due_s, target, payload))
            self._cond.notify()
        return True

    def pending(self) -> int:
        with self._cond:
            return len(self._queue)

    def _run(self) -> None:
        while True:
            with self._cond:
                while True:
                    now = time.monotonic()
                    if self._queue and self._queue[0][0] <= now:
                        _, target, payload = self._queue.popleft()
                        break
                    if not self._queue and self._closing:
                        return
                    self._cond.wait(self._queue[0][0] - now if self._queue else None)
            try:
                self._send(target, payload)
            except Exception:  # a closed publisher at shutdown: count it, keep the line alive
                self.send_errors += 1

    def close(self, timeout_s: float = CLOSE_WAIT_S) -> None:
        """Deliver what is in flight (as TCP does before FIN), then stop the thread."""
        with self._cond:
            self._closing = True
            self._cond.notify()
        self._thread.join(timeout_s)
