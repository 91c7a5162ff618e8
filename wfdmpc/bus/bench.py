"""``wfdmpc bench bus --json``: loopback round trip of ~1 KiB messages between two processes.

Two numbers, both with an echo child process (spawn start method) on 127.0.0.1:

- ``raw``: bare Zenoh, 1024-byte payloads, the echo reads a FIFO handler and puts them back;
- ``endpoint``: the full wfdmpc path both ways — encode → Zenoh → validate-decode in the
  callback → queue → ``recv`` — with the real ADMM exchange: an :class:`AdmmBroadcast`
  (8 arrays of M = 16, 1118 bytes) out and an :class:`AdmmIterate` (1014 bytes) back.

Round trips are sequential (one in flight), so the median is a latency, not a throughput.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from typing import Any

import numpy as np

from wfdmpc.bus import schema
from wfdmpc.bus.codec import Limits
from wfdmpc.bus.endpoint import Endpoint, Received
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import AdmmBroadcast, AdmmIterate, Kind
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

KEYS = FarmKeys("bench")
HORIZON = 16
LIMITS = Limits(n_turbines=1, horizon=HORIZON)
RAW_BYTES = 1024
TIMEOUT_S = 10.0  # any single round trip slower than this aborts the benchmark


def _raw_echo(port: int, count: int) -> None:
    """Child: echo ``count`` raw payloads from probe/ping to probe/pong (no callbacks)."""
    import zenoh

    with zenoh.open(BusSettings.spoke(port).to_zenoh()) as session:
        sub = session.declare_subscriber(KEYS.probe("ping"))
        pub = session.declare_publisher(KEYS.probe("pong"), express=True,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        for _ in range(count):
            sample = sub.recv()
            pub.put(sample.payload.to_bytes())


def _endpoint_echo(port: int, count: int) -> None:
    """Child: answer each broadcast with an iterate, through the wfdmpc endpoint."""
    rng = np.random.default_rng(1)
    with Endpoint(BusSettings.spoke(port), KEYS, "agent", 0, LIMITS,
                  watch_liveliness=False) as bus:
        bus.subscribe(KEYS.admm_broadcast(), Kind.ADMM_BROADCAST)
        key = KEYS.admm_iterate(0)
        answered = 0
        while answered < count:
            event = bus.recv(timeout_s=TIMEOUT_S)
            if event is None:
                return
            if not isinstance(event, Received) or not isinstance(event.message, AdmmBroadcast):
                continue  # subscribed to broadcasts only
            msg = event.message
            bus.publish(key, AdmmIterate(
                step=msg.step, iteration=msg.iteration, time_s=msg.time_s, turbine=0,
                power_W=3e6 + rng.random(HORIZON), mean_force_N=4e5 + rng.random(HORIZON),
                ct=np.full(HORIZON, 1.5), extras=np.zeros(72)))
            answered += 1


def _stats(rtt_s: list[float]) -> dict[str, float]:
    a = np.asarray(rtt_s) * 1e6
    return {"median_us": float(np.median(a)), "p90_us": float(np.percentile(a, 90)),
            "p99_us": float(np.percentile(a, 99)), "n": int(a.size)}


def _bench_raw(n: int, warmup: int) -> dict[str, Any]:
    import zenoh

    ctx = multiprocessing.get_context("spawn")
    port = free_loopback_port()
    with zenoh.open(BusSettings.hub(port).to_zenoh()) as session:
        sub = session.declare_subscriber(KEYS.probe("pong"))
        pub = session.declare_publisher(KEYS.probe("ping"), express=True,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        child = ctx.Process(target=_raw_echo, args=(port, n + warmup), daemon=True)
        child.start()
        try:
            deadline = time.monotonic() + TIMEOUT_S
            # zenoh's stub says bool; at runtime it is a MatchingStatus (zenoh 1.x)
            while not pub.matching_status.matching:  # type: ignore[attr-defined]
                if time.monotonic() > deadline:
                    raise RuntimeError("echo child never subscribed")
                time.sleep(0.005)
            payload = bytes(RAW_BYTES)
            rtt = []
            for i in range(n + warmup):
                t0 = time.perf_counter()
                pub.put(payload)
                if sub.recv() is None:
                    raise RuntimeError("no echo")
                if i >= warmup:
                    rtt.append(time.perf_counter() - t0)
        finally:
            child.join(timeout=TIMEOUT_S)
            if child.is_alive():
                child.kill()
                child.join()
    return {"payload_bytes": RAW_BYTES, **_stats(rtt)}


def _bench_endpoint(n: int, warmup: int) -> dict[str, Any]:
    ctx = multiprocessing.get_context("spawn")
    port = free_loopback_port()
    rng = np.random.default_rng(0)
    arrays = tuple(rng.standard_normal(HORIZON) for _ in range(8))
    with Endpoint(BusSettings.hub(port), KEYS, "tool", "bench", LIMITS,
                  watch_liveliness=False) as bus:
        bus.subscribe(KEYS.admm_iterate(0), Kind.ADMM_ITERATE)
        child = ctx.Process(target=_endpoint_echo, args=(port, n + warmup), daemon=True)
        child.start()
        try:
            if not bus.wait_subscribers(KEYS.admm_broadcast(), TIMEOUT_S):
                raise RuntimeError("echo child never subscribed")
            rtt = []
            for i in range(n + warmup):
                t0 = time.perf_counter()
                bus.publish(KEYS.admm_broadcast(), AdmmBroadcast(
                    step=1, iteration=i, time_s=1.0, done=False, restart=False,
                    select_iteration=-1, price=arrays[0], mean_force_N=arrays[1],
                    mix=np.concatenate(arrays[2:])[:schema.MAX_EXTRAS]))
                event = bus.recv(timeout_s=TIMEOUT_S)
                if (not isinstance(event, Received) or not isinstance(event.message, AdmmIterate)
                        or event.message.iteration != i):
                    raise RuntimeError(f"round trip {i}: got {event!r}")
                if i >= warmup:
                    rtt.append(time.perf_counter() - t0)
            counters = bus.counters()
        finally:
            child.join(timeout=TIMEOUT_S)
            if child.is_alive():
                child.kill()
                child.join()
    return {"out_kind": "ADMM_BROADCAST", "back_kind": "ADMM_ITERATE",
            "bad": counters.n_bad, **_stats(rtt)}


def run_benchmark(n: int = 2000, warmup: int = 100) -> dict[str, Any]:
    """Median/p90/p99 round trip (µs) of the raw and the full endpoint path."""
    return {"benchmark": "bus_round_trip", "transport": "tcp loopback, peer mode",
            "raw": _bench_raw(n, warmup), "endpoint": _bench_endpoint(n, warmup)}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bus", help="loopback round trip of ~1 KiB messages (raw and endpoint)")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--n", type=int, default=2000, help="timed round trips per path")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(json.dumps(run_benchmark(args.n)))
    return 0


if __name__ == "__main__":
    print(json.dumps(run_benchmark()))
