"""Connectivity probes for a multi-host deployment: a router, an echo and a pinger.

Run inside namespaces (see ``hosts.probe.json``)::

    python -m deploy.netns.probe router --listen tcp/10.77.0.1:7447
    python -m deploy.netns.probe echo --connect tcp/10.77.0.1:7447
    python -m deploy.netns.probe ping --connect tcp/10.77.0.1:7447 --n 50

The echo and the pinger are Zenoh *clients*, so every message goes through the router. The
echo declares a liveliness token; the pinger waits for it (liveliness PUT), measures ``n``
sequential round trips of a 1 KiB payload (probe/ping → echo → probe/pong), tells the echo
to stop and waits for its token's DELETE. The pinger prints one JSON line and exits 0 only if
all of that happened.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.security import run_router
from wfdmpc.bus.zconfig import BusSettings

KEYS = FarmKeys("netns")
PAYLOAD_BYTES = 1024
STOP = b"stop"
TIMEOUT_S = 20.0  # any single wait (token, matching, one round trip) longer than this fails


def _client(connect: str) -> Any:
    import zenoh

    return zenoh.open(BusSettings(mode="client", connect=(connect,)).to_zenoh())


def echo(connect: str) -> int:
    """Answer every ping with the same bytes until STOP (or TIMEOUT_S of silence)."""
    import zenoh

    with _client(connect) as session:
        token = session.liveliness().declare_token(KEYS.alive("tool", "echo"))
        sub = session.declare_subscriber(KEYS.probe("ping"))
        pub = session.declare_publisher(KEYS.probe("pong"), express=True,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        answered = 0
        while True:
            sample = sub.recv()  # blocking FIFO; returns when the session closes
            payload = sample.payload.to_bytes()
            if payload == STOP:
                break
            pub.put(payload)
            answered += 1
        token.undeclare()
        print(json.dumps({"probe": "echo", "answered": answered}), flush=True)
    return 0


def _wait_liveliness(queue: Any, alive: bool, timeout_s: float) -> float | None:
    """Seconds until the echo's token is seen PUT (alive) / DELETE, or None on timeout."""
    import zenoh

    t0 = time.monotonic()
    want = zenoh.SampleKind.PUT if alive else zenoh.SampleKind.DELETE
    while time.monotonic() - t0 < timeout_s:
        sample = queue.try_recv()
        if sample is None:
            time.sleep(0.002)
            continue
        if str(sample.key_expr) == KEYS.alive("tool", "echo") and sample.kind == want:
            return time.monotonic() - t0
    return None


def ping(connect: str, n: int, warmup: int = 5) -> dict[str, Any]:
    """The pinger's report: round-trip stats (ms) and the liveliness events seen."""
    import zenoh

    report: dict[str, Any] = {"probe": "ping", "connect": connect, "n": n, "ok": False}
    with _client(connect) as session:
        alive = session.liveliness().declare_subscriber(KEYS.alive_all("tool"), history=True)
        sub = session.declare_subscriber(KEYS.probe("pong"))
        pub = session.declare_publisher(KEYS.probe("ping"), express=True,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        report["alive_after_s"] = _wait_liveliness(alive, True, TIMEOUT_S)
        deadline = time.monotonic() + TIMEOUT_S
        while not pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.005)
        if report["alive_after_s"] is None or not pub.matching_status.matching:
            report["error"] = "echo never appeared"
            return report
        payload = bytes(PAYLOAD_BYTES)
        rtt_s = []
        for i in range(n + warmup):
            t0 = time.perf_counter()
            pub.put(payload)
            got = None
            while got is None and time.perf_counter() - t0 < TIMEOUT_S:
                got = sub.try_recv()
                if got is None:
                    time.sleep(0.0001)
            if got is None:
                report["error"] = f"round trip {i} timed out"
                return report
            if i >= warmup:
                rtt_s.append(time.perf_counter() - t0)
        pub.put(STOP)
        report["delete_after_s"] = _wait_liveliness(alive, False, TIMEOUT_S)
        ms = np.asarray(rtt_s) * 1e3
        report.update(median_ms=float(np.median(ms)), p90_ms=float(np.percentile(ms, 90)),
                      max_ms=float(ms.max()), min_ms=float(ms.min()),
                      ok=report["delete_after_s"] is not None)
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m deploy.netns.probe", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("router", help="a plain-TCP Zenoh router (prints READY, serves)")
    r.add_argument("--listen", action="append", required=True)
    e = sub.add_parser("echo", help="answer pings through the router")
    e.add_argument("--connect", required=True)
    p = sub.add_parser("ping", help="measure round trips to the echo; print JSON")
    p.add_argument("--connect", required=True)
    p.add_argument("--n", type=int, default=50)
    args = ap.parse_args(argv)
    if args.command == "router":
        run_router(BusSettings(mode="router", listen=tuple(args.listen), gossip_scouting=False))
        return 0
    if args.command == "echo":
        return echo(args.connect)
    report = ping(args.connect, args.n)
    print(json.dumps(report), flush=True)
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
