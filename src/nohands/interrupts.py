"""Interrupt signals: handled inside a block, or asked to stop a solve at its next safe point."""
from __future__ import annotations

import contextlib
import signal
import sys
import threading

__all__ = ["in_native_solve", "interrupts_handled", "signal_received", "stops_on_signal"]

_RECEIVED = threading.Event()  # a signal arrived inside the outermost stops_on_signal block
_DEPTH = [0]  # stops_on_signal blocks open (main thread)
_NATIVE = [0]  # IPOPT's own iterations running (in_native_solve blocks open)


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


def signal_received() -> bool:
    """Whether SIGINT or SIGTERM arrived inside the (last) outermost ``stops_on_signal``
    block."""
    return _RECEIVED.is_set()


@contextlib.contextmanager
def in_native_solve():
    """Inside the block IPOPT iterates in native code and calls back into Python: a second
    signal raises nothing there (raised at a callback's first line, before its guard, it
    would escape as a printed traceback; a sweep's Ctrl-C reaches a worker twice, from the
    terminal and from the sweep), since the first already stops IPOPT at its next
    iteration."""
    _NATIVE[0] += 1
    try:
        yield
    finally:
        _NATIVE[0] -= 1


def _request_stop(signum, frame) -> None:
    if _RECEIVED.is_set():
        if _NATIVE[0]:
            return
        raise KeyboardInterrupt
    _RECEIVED.set()
    # one write with its newline: a process killed after it leaves no line unended (a
    # sweep's workers and the sweep share stderr)
    sys.stderr.write("nohands: stopping at the next safe point (interrupt again to stop at "
                     "once)\n")
    sys.stderr.flush()


@contextlib.contextmanager
def stops_on_signal():
    """Inside the block (main thread) the first SIGINT or SIGTERM raises nothing: it sets
    ``signal_received()``, which IPOPT's callback, a guess' simulation and the start loops
    check, so a solve stops at its next safe point with what it reached (docs/tasks.md,
    "Run folders"); a second one raises KeyboardInterrupt (outside IPOPT's own iterations,
    ``in_native_solve``). The outermost block starts with no signal received."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _DEPTH[0] == 0:
        _RECEIVED.clear()
    _DEPTH[0] += 1
    try:
        with interrupts_handled(_request_stop):
            yield
    finally:
        _DEPTH[0] -= 1
