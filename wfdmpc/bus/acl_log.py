"""The secure router's log of every ACL denial, read from Zenoh's own decisions.

Zenoh logs its access-control decisions only at trace level (target
``zenoh::net::routing::interceptor::access_control``), to the process's stdout, one line per
decision: ``<zid> on …CertCommonName(<cn>)… is unauthorized to <Action> (<flow>) on <key>``, or
``Using cached result: <zid> is unauthorized to …`` for a key whose permissions it has cached.
When a key is first used it also evaluates every action on it in a row ("caching permissions
for `<key>`"): those evaluations are not denials and are skipped.

:class:`DenialLog` takes those lines over (fd 1 becomes a pipe read by a thread; the process's
own prints go to the original stdout) and keeps, per (CN, action, flow, key), the number of
denials, rewritten atomically as JSON lines every :data:`FLUSH_S` and at close, and prints the
first denial of each to stderr (the router's log).
"""

from __future__ import annotations

import json
import os
import re
import sys
import threading
import time
from collections import Counter
from pathlib import Path

ZENOH_ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
LOG_FILTER = f"{ZENOH_ACL_TARGET}=trace,warn"
FLUSH_S = 1.0

_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_CACHING = re.compile(r"caching permissions for `([^`]*)`")
_DECISION = re.compile(r"(?:Using cached result: )?(?P<zid>[0-9a-f]+)(?: on (?P<who>\S+))? is "
                       r"(?P<verdict>authorized|unauthorized) to (?P<action>.+?) "
                       r"\((?P<flow>ingress|egress)\) on (?P<key>\S+)")
_CN = re.compile(r"CertCommonName\(([^)]*)\)")


class DenialParser:
    """Turns Zenoh's ACL trace lines into denials (cn, action, flow, key)."""

    def __init__(self) -> None:
        self.cn_of_zid: dict[str, str] = {}
        self._block: dict[str, str] = {}  # thread -> key whose permissions are being cached

    def feed(self, raw: str) -> tuple[str, str, str, str] | None:
        line = _ANSI.sub("", raw)
        m_thread = _THREAD.search(line)
        thread = m_thread.group(1) if m_thread else ""
        if (m := _CACHING.search(line)) is not None:
            self._block[thread] = m.group(1)
            return None
        d = _DECISION.search(line)
        if d is None:
            self._block.pop(thread, None)
            return None
        if d["who"] and (cn := _CN.search(d["who"])) is not None:
            self.cn_of_zid[d["zid"]] = cn.group(1)
        cached = line.find("Using cached result") >= 0
        if not cached and self._block.get(thread) == d["key"]:
            return None  # an evaluation while caching the key's permissions, not a message
        self._block.pop(thread, None)
        if d["verdict"] != "unauthorized":
            return None
        return (self.cn_of_zid.get(d["zid"], d["zid"]), d["action"], d["flow"], d["key"])


class DenialLog:
    """Capture this process's Zenoh ACL trace into ``path`` (JSON lines with counts).

    Call :meth:`start` before the first Zenoh session is opened, :meth:`close` after the last.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.counts: Counter[tuple[str, str, str, str]] = Counter()
        self._parser = DenialParser()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._read_fd = -1
        self._stdout_fd = -1
        self._dirty = False

    def start(self) -> None:
        import zenoh

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text("")
        sys.stdout.flush()
        self._stdout_fd = os.dup(1)
        self._read_fd, write_fd = os.pipe()
        os.dup2(write_fd, 1)
        os.close(write_fd)
        sys.stdout = os.fdopen(os.dup(self._stdout_fd), "w", buffering=1)
        os.environ["RUST_LOG"] = LOG_FILTER  # the trace target must be on whatever RUST_LOG says
        zenoh.init_log_from_env_or(LOG_FILTER)
        self._thread = threading.Thread(target=self._read, name="acl-denials", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        last = time.monotonic()
        with os.fdopen(self._read_fd, "r", errors="replace") as pipe:
            for raw in pipe:
                denial = self._parser.feed(raw)
                if denial is not None:
                    with self._lock:
                        first = denial not in self.counts
                        self.counts[denial] += 1
                        self._dirty = True
                    if first:
                        cn, action, flow, key = denial
                        print(f"router: ACL denied {cn}: {action} ({flow}) on {key}",
                              file=sys.stderr, flush=True)
                if time.monotonic() - last >= FLUSH_S:
                    self.flush()
                    last = time.monotonic()

    def flush(self) -> None:
        with self._lock:
            if not self._dirty:
                return
            rows = [{"cn": cn, "action": a, "flow": f, "key": k, "count": n}
                    for (cn, a, f, k), n in sorted(self.counts.items())]
            self._dirty = False
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
        tmp.replace(self.path)

    def close(self) -> None:
        """Stop capturing (fd 1 back to the original stdout), read what is left, flush."""
        if self._thread is None:
            return
        sys.stdout.flush()
        os.dup2(self._stdout_fd, 1)  # closes the pipe's last write end: the reader sees EOF
        self._thread.join(timeout=5.0)
        self._thread = None
        self.flush()
