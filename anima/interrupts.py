"""SIGINT for the commands that must stop cleanly on it wherever they were started."""

from __future__ import annotations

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
