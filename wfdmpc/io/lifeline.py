"""Children that die with their parent: the parent-death signal, the launcher's second line.

The first line is the launcher's liveliness token (roles started with ``--follow-launcher``
leave when it goes). A child that has not reached the bus yet (still importing), or a router,
which follows no token, would outlive a SIGKILLed launcher; so the launcher passes its pid in
``WFDMPC_PARENT_PID`` and every child asks the kernel, first thing, for SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)``, Linux). A parent that died before the child armed it is
caught by comparing ``getppid()`` with the pid passed down.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PARENT_ENV = "WFDMPC_PARENT_PID"
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def child_env() -> dict[str, str]:
    """Environment entries that make a child started now follow this process."""
    return {PARENT_ENV: str(os.getpid())}


def die_with_parent(parent_pid: int, sig: int = signal.SIGKILL) -> bool:
    """Arm the parent-death signal; exit at once if ``parent_pid`` is already gone.

    True if armed; False off Linux or where prctl is refused (the token is then the only line).
    Note: Linux sends the signal when the parent *thread* that forked the child ends, so the
    launcher starts its children from its main thread.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
    if os.getppid() != parent_pid:
        os._exit(1)  # the parent died before the signal was armed: nobody is left to follow
    return armed


def follow_parent_from_env() -> bool:
    """Arm the parent-death signal if the launcher asked for it (and do not pass the request
    on: the child's own children follow the child, if it asks them to)."""
    value = os.environ.pop(PARENT_ENV, None)
    if value is None or not value.isdigit():
        return False
    return die_with_parent(int(value))
