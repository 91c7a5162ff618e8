"""A real child process (spawn start method) holds a liveliness token; the parent sees it die.

SIGKILL closes the child's TCP links at once, so the DELETE should come within milliseconds;
SIGSTOP (a frozen process) is only noticed when the lease (1000 ms here) expires. Latencies are
printed (pytest -s) and only bounded loosely: the machine is shared.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

from bus_samples import LIMITS

from wfdmpc.bus import FarmKeys
from wfdmpc.bus.endpoint import Endpoint, Liveness
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

KEYS = FarmKeys("test-liveliness")
CHILD_LIFETIME_S = 60.0  # the child exits by itself if the test never kills it


def hold_token(port: int, turbine: int) -> None:
    """Child process: join the bus as agent ``turbine`` and just stay alive."""
    with Endpoint(BusSettings.spoke(port), KEYS, "agent", turbine, LIMITS,
                  watch_liveliness=False):
        time.sleep(CHILD_LIFETIME_S)


def _wait_liveness(bus: Endpoint, ident: str, alive: bool, timeout_s: float) -> Liveness:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        event = bus.recv(timeout_s=0.02)
        if isinstance(event, Liveness) and event.ident == ident and event.alive == alive:
            return event
    raise AssertionError(f"no liveliness {'PUT' if alive else 'DELETE'} for agent {ident} "
                         f"within {timeout_s} s")


def _run(sig: signal.Signals, turbine: int) -> float:
    """Start a child, wait for its token, send ``sig``; return seconds until the DELETE."""
    ctx = multiprocessing.get_context("spawn")
    port = free_loopback_port()
    child = None
    with Endpoint(BusSettings.hub(port), KEYS, "launcher", 0, LIMITS) as bus:
        try:
            child = ctx.Process(target=hold_token, args=(port, turbine), daemon=True)
            child.start()
            _wait_liveness(bus, str(turbine), alive=True, timeout_s=30.0)
            assert ("agent", str(turbine)) in bus.alive_peers()
            t_signal = time.monotonic()
            os.kill(child.pid, sig)
            event = _wait_liveness(bus, str(turbine), alive=False, timeout_s=10.0)
            assert ("agent", str(turbine)) not in bus.alive_peers()
            return event.t_recv_s - t_signal
        finally:
            if child is not None and child.is_alive():
                os.kill(child.pid, signal.SIGKILL)
                if sig == signal.SIGSTOP:
                    os.kill(child.pid, signal.SIGCONT)
            if child is not None:
                child.join(timeout=10.0)


def test_sigkilled_child_is_seen_dead() -> None:
    latency_s = _run(signal.SIGKILL, turbine=3)
    print(f"\nliveliness DELETE after SIGKILL: {latency_s * 1e3:.1f} ms")
    assert latency_s < 5.0


def test_frozen_child_is_seen_dead_after_the_lease() -> None:
    latency_s = _run(signal.SIGSTOP, turbine=2)
    print(f"\nliveliness DELETE after SIGSTOP (lease 1000 ms): {latency_s * 1e3:.1f} ms")
    # a frozen process keeps its TCP link open: only the lease can tell, so not before ~lease
    assert 0.3 < latency_s < 5.0
