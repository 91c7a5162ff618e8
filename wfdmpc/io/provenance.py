"""Who wrote a run: version, source commit, command line, host and process (for summary.json)."""

from __future__ import annotations

import functools
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

from wfdmpc import __version__

_SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the checkout that holds wfdmpc/
GIT_TIMEOUT_S = 5.0


@functools.cache
def git_commit() -> str | None:
    """The commit of the wfdmpc source when it is a git checkout (a ``-dirty`` suffix when the
    tracked files differ from it); None for an installed copy or when git is missing."""
    if not (_SOURCE_ROOT / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(_SOURCE_ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=True)
        dirty = subprocess.run(["git", "-C", str(_SOURCE_ROOT), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=GIT_TIMEOUT_S, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def provenance() -> dict[str, Any]:
    """The writer's fields of :class:`wfdmpc.io.run_summary.RunSummary` (times excluded)."""
    return {"wfdmpc_version": __version__, "git_commit": git_commit(),
            "command_line": list(sys.argv), "host": socket.gethostname(), "pid": os.getpid()}
