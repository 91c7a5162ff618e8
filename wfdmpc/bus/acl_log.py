"""The secure router's log of every ACL denial, read from Zenoh's own decisions.

Zenoh logs its access-control decisions only at trace level (target
``zenoh::net::routing::interceptor::access_control``), to the process's stdout, one line per
decision: ``<zid> on …CertCommonName(<cn>)… is unauthorized to <Action> (<flow>) on <key>``, or
``Using cached result: <zid> is unauthorized to …`` for a key whose permissions it has cached.
When a key is first used it also evaluates every action on it in a row ("caching permissions
for `<key>`"): those evaluations are not denials and are skipped.

:class:`DenialLog` takes those lines over (fd 1 becomes a pipe read by a helper process; the
router's own prints go to the original stdout); :func:`follow` keeps, per (CN, action, flow,
key), the number of denials, rewritten atomically as JSON lines every :data:`FLUSH_S` and at the
end, and prints the first denial of each to stderr (the router's log).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import IO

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


def follow(lines: IO[str], path: Path) -> Counter[tuple[str, str, str, str]]:
    """Read Zenoh's ACL trace from ``lines`` to its end; keep the denials in ``path`` (JSON
    lines, rewritten every :data:`FLUSH_S` and at the end); print each first denial to stderr."""
    parser = DenialParser()
    counts: Counter[tuple[str, str, str, str]] = Counter()
    dirty, last = False, time.monotonic()
    for raw in lines:
        denial = parser.feed(raw)
        if denial is not None:
            if denial not in counts:
                cn, action, flow, key = denial
                print(f"router: ACL denied {cn}: {action} ({flow}) on {key}", file=sys.stderr,
                      flush=True)
            counts[denial] += 1
            dirty = True
        if dirty and time.monotonic() - last >= FLUSH_S:
            _write(path, counts)
            dirty, last = False, time.monotonic()
    _write(path, counts)
    return counts


def _write(path: Path, counts: Counter[tuple[str, str, str, str]]) -> None:
    rows = [{"cn": cn, "action": a, "flow": f, "key": k, "count": n}
            for (cn, a, f, k), n in sorted(counts.items())]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    tmp.replace(path)


class DenialLog:
    """Capture this process's Zenoh ACL trace into ``path`` (JSON lines with counts).

    fd 1 becomes a pipe read by a helper *process* (``python -m wfdmpc.bus.acl_log PATH``): a
    reader thread here would need the GIL, which ``session.close()`` holds while Zenoh's threads
    block on a full pipe — a deadlock seen on a loaded machine. Call :meth:`start` before the
    first Zenoh session is opened, :meth:`close` after the last.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._reader: subprocess.Popen[bytes] | None = None
        self._stdout_fd = -1

    def start(self) -> None:
        import zenoh

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text("")
        sys.stdout.flush()
        self._stdout_fd = os.dup(1)
        read_fd, write_fd = os.pipe()
        try:
            self._reader = subprocess.Popen(
                [sys.executable, "-m", "wfdmpc.bus.acl_log", str(self.path)], stdin=read_fd,
                stdout=subprocess.DEVNULL, close_fds=True)
        finally:
            os.close(read_fd)
        os.dup2(write_fd, 1)
        os.close(write_fd)
        sys.stdout = os.fdopen(os.dup(self._stdout_fd), "w", buffering=1)
        os.environ["RUST_LOG"] = LOG_FILTER  # the trace target must be on whatever RUST_LOG says
        zenoh.init_log_from_env_or(LOG_FILTER)

    def close(self, timeout_s: float = 30.0) -> None:
        """Stop capturing (fd 1 back to the original stdout: the helper reads to the end and
        writes the log) and wait for the helper."""
        if self._reader is None:
            return
        sys.stdout.flush()
        os.dup2(self._stdout_fd, 1)  # closes the pipe's only write end: the helper sees EOF
        try:
            self._reader.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._reader.kill()
            self._reader.wait()
        self._reader = None


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m wfdmpc.bus.acl_log FILE  (Zenoh's ACL trace on stdin)",
              file=sys.stderr)
        return 2
    # The router's signals reach this helper too (the launcher signals the router's whole
    # session): ended by them it would lose the denials since its last periodic write (a run
    # shorter than FLUSH_S lost them all). It ends at EOF instead, which comes when the router
    # closes the pipe or dies; a SIGKILL still ends it.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    follow(sys.stdin, Path(args[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
