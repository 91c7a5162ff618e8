"""Session set-up cost of mutual TLS vs plain TCP: ``python -m deploy.secure.bench_connect``.

Starts two routers in child processes on loopback (one mTLS + ACL from freshly generated
certificates, one plain TCP), then times ``zenoh.open`` + ``close`` of a client session ``n``
times against each, ``PAUSE_S`` apart. Prints one JSON object (milliseconds). On a loaded
machine the TLS handshake's CPU work shows first: run it when the machine is quiet.
"""

from __future__ import annotations

import argparse
import json
import select
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from wfdmpc.bus.security import gen_certs, role_settings
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

TIMEOUT_S = 20.0
PAUSE_S = 0.2


def _router(argv: list[str]) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, "-m", *argv], stdout=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], TIMEOUT_S)
    if not ready or not proc.stdout.readline().startswith("READY"):  # type: ignore[union-attr]
        proc.kill()
        raise RuntimeError(f"router {argv} did not start")
    return proc


def _time_opens(settings: BusSettings, n: int) -> dict[str, float]:
    import zenoh

    open_ms = []
    for _ in range(n):
        t0 = time.perf_counter()
        session = zenoh.open(settings.to_zenoh())
        open_ms.append((time.perf_counter() - t0) * 1e3)
        session.close()
        time.sleep(PAUSE_S)
    a = np.asarray(open_ms)
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)), "n": n}


def run(n: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as certs:
        gen_certs(certs, "bench", 1)
        tls_ep = f"tls/127.0.0.1:{free_loopback_port()}"
        tcp_ep = f"tcp/127.0.0.1:{free_loopback_port()}"
        routers = [_router(["wfdmpc.bus.security", "router", certs, "--listen", tls_ep]),
                   _router(["deploy.netns.probe", "router", "--listen", tcp_ep])]
        try:
            tls = _time_opens(role_settings(certs, "agent-0", (tls_ep,)), n)
            tcp = _time_opens(BusSettings(mode="client", connect=(tcp_ep,)), n)
        finally:
            for proc in routers:
                proc.terminate()
                proc.wait(timeout=TIMEOUT_S)
    return {"benchmark": "session_setup", "transport": "loopback, client → router",
            "mtls_acl": tls, "plain_tcp": tcp}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20)
    print(json.dumps(run(ap.parse_args(argv).n)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
