"""``wfdmpc bench bus --json``: loopback round trip of ~1 KiB messages between two processes.

Two numbers, both with an echo child process (spawn start method) on 127.0.0.1:

- ``raw``: bare Zenoh, 1024-byte payloads, the echo reads a FIFO handler and puts them back;
- ``endpoint``: the full wfdmpc path both ways — encode → Zenoh → validate-decode in the
  callback → queue → ``recv`` — with the real ADMM exchange: an :class:`AdmmBroadcast`
  (8 arrays of M = 16, 1118 bytes) out and an :class:`AdmmIterate` (1014 bytes) back.

With ``--secure``, the same endpoint round trip also goes through a router process, twice: a
plain-TCP router, and a mutual-TLS router enforcing the topic table's ACL and logging its denials
(``wfdmpc router --secure DIR --deny-log FILE``, as a secure deployment runs it), the two ends
being TLS clients with the ``aggregator`` and ``agent-0`` certificates.

Round trips are sequential (one in flight), so the median is a latency, not a throughput.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import subprocess
import sys
import tempfile
import time
from pathlib import Path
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


def _endpoint_echo(port: int, count: int, settings: BusSettings | None = None) -> None:
    """Child: answer each broadcast with an iterate, through the wfdmpc endpoint."""
    rng = np.random.default_rng(1)
    with Endpoint(settings or BusSettings.spoke(port), KEYS, "agent", 0, LIMITS,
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


def _bench_endpoint(n: int, warmup: int, hub: BusSettings | None = None,
                    spoke: BusSettings | None = None) -> dict[str, Any]:
    ctx = multiprocessing.get_context("spawn")
    port = free_loopback_port()
    rng = np.random.default_rng(0)
    arrays = tuple(rng.standard_normal(HORIZON) for _ in range(8))
    role = "tool" if hub is None else "aggregator"
    with Endpoint(hub or BusSettings.hub(port), KEYS, role, "bench", LIMITS,
                  watch_liveliness=False) as bus:
        bus.subscribe(KEYS.admm_iterate(0), Kind.ADMM_ITERATE)
        child = ctx.Process(target=_endpoint_echo, args=(port, n + warmup, spoke), daemon=True)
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


def _router(args: list[str]) -> subprocess.Popen[str]:
    """A ``wfdmpc router`` process, once it prints READY."""
    proc = subprocess.Popen([sys.executable, "-m", "wfdmpc", "router", *args],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    if not line.startswith("READY"):
        proc.kill()
        proc.wait()
        raise RuntimeError(f"router did not start: {line!r}")
    return proc


def _bench_via_router(n: int, warmup: int, secure: bool, deny_log: bool = True
                      ) -> dict[str, Any]:
    """The endpoint round trip between two clients of a router process (plain or secure)."""
    from wfdmpc.bus.security import gen_certs, role_settings

    port = free_loopback_port()
    with tempfile.TemporaryDirectory(prefix="wfdmpc-bench-bus-") as tmp:
        if secure:
            certs = gen_certs(Path(tmp) / "certs", KEYS.farm, 1)
            endpoint = f"tls/127.0.0.1:{port}"
            log = ["--deny-log", str(Path(tmp) / "denials.jsonl")] if deny_log else []
            proc = _router(["--listen", endpoint, "--secure", str(certs), *log])
            hub = role_settings(certs, "aggregator", (endpoint,))
            spoke = role_settings(certs, "agent-0", (endpoint,))
        else:
            endpoint = f"tcp/127.0.0.1:{port}"
            proc = _router(["--listen", endpoint])
            hub = spoke = BusSettings(mode="client", connect=(endpoint,))
        try:
            out = _bench_endpoint(n, warmup, hub, spoke)
        finally:
            proc.terminate()
            proc.wait(timeout=TIMEOUT_S)
        if secure and deny_log:
            denials = Path(tmp) / "denials.jsonl"
            out["acl_denials"] = sum(json.loads(x)["count"]
                                     for x in denials.read_text().splitlines() if x.strip())
    name = ("mTLS + ACL" + (" + denial log" if deny_log else "")) if secure else "plain tcp"
    return {"router": name, **out}


def run_benchmark(n: int = 2000, warmup: int = 100, secure: bool = False) -> dict[str, Any]:
    """Median/p90/p99 round trip (µs) of the raw and the full endpoint path (and, with
    ``secure``, of the endpoint path through a plain and a secure router)."""
    out = {"benchmark": "bus_round_trip", "transport": "tcp loopback, peer mode",
           "raw": _bench_raw(n, warmup), "endpoint": _bench_endpoint(n, warmup)}
    if secure:
        out["router_plain"] = _bench_via_router(n, warmup, secure=False)
        out["router_secure"] = _bench_via_router(n, warmup, secure=True)
        # the denial log makes Zenoh trace every ACL decision: its share of the cost
        out["router_secure_no_denial_log"] = _bench_via_router(n, warmup, True, deny_log=False)
    return out


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bus", help="loopback round trip of ~1 KiB messages (raw and endpoint)")
    p.add_argument("--json", action="store_true", help="print one JSON object (the default)")
    p.add_argument("--n", type=int, default=2000, help="timed round trips per path")
    p.add_argument("--secure", action="store_true",
                   help="also through a plain and a mutual-TLS + ACL router process")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(json.dumps(run_benchmark(args.n, secure=args.secure)))
    return 0


if __name__ == "__main__":
    print(json.dumps(run_benchmark()))
