"""One writer per run directory: ``DIR/train.lock``.

The lock is the kernel's ``flock`` on that file, so it is released however its
holder ends (a kill -9, a crash): a lock file left by a dead process is taken
over by the next ``anima train``. What the file says (``pid N on HOST``) only
names the holder in the refusal. The holder removes the file when it is done.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
from pathlib import Path

from anima.errors import UsageError

NAME = "train.lock"


@contextlib.contextmanager
def held(run_dir: Path):
    """Hold ``run_dir``'s lock for the block; UsageError (one line) if a live process
    holds it."""
    path = Path(run_dir) / NAME
    fd = _acquire(path)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)


def _acquire(path: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise UsageError(f"{path.parent} is being trained by {holder}: wait for it or stop "
                             "it, or choose another --run-dir") from None
        if _is_still(path, fd):
            break
        os.close(fd)  # its holder removed the file after we opened it: open the new one
    os.ftruncate(fd, 0)
    os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
    os.fsync(fd)
    return fd


def _is_still(path: Path, fd: int) -> bool:
    """Whether ``path`` is still the file open as ``fd``."""
    try:
        now, opened = os.stat(path), os.fstat(fd)
    except FileNotFoundError:
        return False
    return (now.st_dev, now.st_ino) == (opened.st_dev, opened.st_ino)


def _holder(fd: int) -> str:
    """Who holds the lock, as its file says (empty while the holder is writing it)."""
    text = os.pread(fd, 256, 0).decode(errors="replace").strip()
    return text or "another process"
