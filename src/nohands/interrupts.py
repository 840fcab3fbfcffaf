"""Interrupt signals: one helper that handles SIGINT and SIGTERM inside a block."""
from __future__ import annotations

import contextlib
import signal

__all__ = ["interrupts_handled"]


@contextlib.contextmanager
def interrupts_handled(handler):
    """SIGINT and SIGTERM go to ``handler`` (or ``signal.SIG_IGN``) inside the block, the
    previous handlers come back after it; outside the main thread nothing changes."""
    previous = {}
    try:
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, handler)
    except ValueError:  # not in the main thread
        pass
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
