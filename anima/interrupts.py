"""SIGINT and SIGTERM for the commands that must stop cleanly on them wherever they were
started (the studio, the sweep driver)."""

from __future__ import annotations

import contextlib
import signal
import threading


def let_sigint_through() -> None:
    """SIGINT as Python's default (KeyboardInterrupt) where it was ignored, as a shell
    starts a background job, so that SIGINT stops the process as Ctrl-C does. What the
    process starts after this inherits it: the workers of a local Ray runtime need it
    (Ray cancels a task by raising SIGINT's KeyboardInterrupt there), and the studio
    needs it to exit as interrupted (uvicorn raises the SIGINT it caught again once it
    has shut down). On a thread other than the main one, a no-op."""
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
        signal.signal(signal.SIGINT, signal.default_int_handler)


@contextlib.contextmanager
def stopped_by_signals():
    """SIGINT and SIGTERM raise KeyboardInterrupt in the block, as Ctrl-C does, SIGINT even
    where it was ignored (the sweep driver: its running trials checkpoint and stop). The
    old handlers come back after. Off the main thread, a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
