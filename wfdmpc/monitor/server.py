"""The monitor's HTTP server: a Bokeh server (page, plots, BokehJS from the wheel) plus
``GET /api/state``, on its own thread so the bus loop of the monitor role stays in charge.

It binds to 127.0.0.1 unless told otherwise; any other address is the caller's explicit choice
(``--bind``), and :data:`EXPOSED_WARNING` says what it means.
"""

from __future__ import annotations

import asyncio
import json
import threading
from typing import Any

from wfdmpc.monitor.state import MonitorState

LOOPBACK_ADDRESS = "127.0.0.1"
EXPOSED_WARNING = ("wfdmpc monitor: WARNING: listening on {address}, not on loopback: anyone who "
                   "can reach port {port} can read this farm's data (no authentication)")
START_TIMEOUT_S = 20.0


def is_loopback(address: str) -> bool:
    import ipaddress

    if address == "localhost":
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


class MonitorServer:
    """Serve ``state`` on http://``address``:``port``/ until :meth:`stop`."""

    def __init__(self, state: MonitorState, port: int, address: str = LOOPBACK_ADDRESS,
                 mode: str = "live") -> None:
        import importlib.util

        if not 0 < port < 65536:
            raise ValueError(f"port = {port} is out of range (allowed: 1..65535)")
        if importlib.util.find_spec("bokeh") is None:
            raise RuntimeError("the monitor needs Bokeh: pip install 'wfdmpc[monitor]'")
        self.state, self.port, self.address, self.mode = state, port, address, mode
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._loop: Any = None

    @property
    def url(self) -> str:
        host = LOOPBACK_ADDRESS if self.address in ("0.0.0.0", "::", "") else self.address
        return f"http://{host}:{self.port}/"

    def start(self) -> None:
        """Start serving; returns once the port listens (raises what the server raised)."""
        self._thread = threading.Thread(target=self._serve, name="wfdmpc-monitor-http",
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise RuntimeError(f"monitor server did not start within {START_TIMEOUT_S} s")
        if self._error is not None:
            raise self._error

    def _serve(self) -> None:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server
        from tornado.ioloop import IOLoop

        from wfdmpc.monitor.page import build_document

        asyncio.set_event_loop(asyncio.new_event_loop())
        try:
            loop = IOLoop.current()
            origins = ([f"{h}:{self.port}" for h in ("127.0.0.1", "localhost")]
                       if is_loopback(self.address) else ["*"])
            app = Application(FunctionHandler(
                lambda doc: build_document(doc, self.state, self.mode)))
            server = Server({"/": app}, io_loop=loop, port=self.port, address=self.address,
                            allow_websocket_origin=origins,
                            extra_patterns=[(r"/api/state", _state_handler(self.state))])
            server.start()
            self._loop = loop
        except BaseException as err:  # reported to start()'s caller
            self._error = err
            self._ready.set()
            return
        self._ready.set()
        loop.start()
        server.stop()
        loop.close(all_fds=True)

    def stop(self) -> None:
        if self._loop is not None:
            self._loop.add_callback(self._loop.stop)
        if self._thread is not None:
            self._thread.join(timeout=10.0)


def _state_handler(state: MonitorState) -> type:
    from tornado.web import RequestHandler

    class StateHandler(RequestHandler):
        def get(self) -> None:
            self.set_header("Content-Type", "application/json")
            self.set_header("Cache-Control", "no-store")
            self.write(json.dumps(state.snapshot()))

    return StateHandler
