"""Processes that end with their parent: sweep workers and the compiling helper."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import threading
import time

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def end_with_parent(parent: int) -> None:
    """Make this process (a sweep worker, a compiling helper) end when its parent ends,
    even by kill -9: on Linux the kernel sends it SIGKILL (prctl PR_SET_PDEATHSIG);
    elsewhere a thread of its own checks every second that its parent is still
    `parent`, the process that started it (0: the present parent; for a sweep worker,
    the sweep's when forked, a fork server's or the sweep's otherwise)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        took = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError, TypeError):  # no libc, or no prctl (not Linux)
        took = False
    parent = parent or os.getppid()  # 0: the parent is not known before this process runs
    if not took:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent ended before the signal was asked for
        os._exit(1)


def _watch_parent(parent: int) -> None:
    """End this process once its parent is no longer `parent` (it was re-parented)."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)
