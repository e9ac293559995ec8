"""SIGINT/SIGTERM during training: checkpoint and stop after the current iteration."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading


class StopFlag:
    """The first signal asks the loop to checkpoint and stop after the current
    iteration; a second one stops at once."""

    def __init__(self):
        self.signum: int | None = None

    def __call__(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        print(f"\n{signal.Signals(signum).name}: checkpointing after this iteration "
              "(again to stop at once)", file=sys.stderr, flush=True)

    @contextlib.contextmanager
    def installed(self):
        """The handlers installed for the block (on the main thread; elsewhere a no-op)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        old = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)
