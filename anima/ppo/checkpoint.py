"""Checkpoints: atomic, checksummed, the last K kept, corrupt ones skipped.

A checkpoint is one file ``checkpoints/step_<step:012d>.ckpt``: a magic line,
the SHA-256 of the payload, then the payload (flax msgpack of a pytree of
arrays and numbers). It is written by :func:`write_atomic`: to a temporary
file in the same folder (``<name>.tmp<pid>``), flushed, fsynced, renamed, the
folder fsynced, so a reader never sees half a checkpoint and a renamed one
survives a power cut; a failed write (a full disk) removes its temporary file.
A truncated or corrupted file fails its checksum and is skipped with a message
naming it; a writer resuming from an older one sets it aside (``.corrupt``).
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import sys
from pathlib import Path
from typing import Any, Callable

from flax import serialization

MAGIC = b"ANIMA-CKPT-1\n"
PATTERN = re.compile(r"step_(\d{12})\.ckpt$")
TEMPORARY = re.compile(r"\.tmp\d+$")  # what write_atomic writes before its rename
CORRUPT = ".corrupt"                  # the suffix of a checkpoint set aside


class CheckpointError(ValueError):
    """No valid checkpoint could be read."""


def path_for(ckpt_dir: Path, step: int) -> Path:
    return Path(ckpt_dir) / f"step_{step:012d}.ckpt"


def save(ckpt_dir: Path, step: int, tree: Any, keep: int = 3) -> Path:
    """Write ``tree`` atomically as the checkpoint of ``step``; keep the last ``keep``."""
    ckpt_dir = Path(ckpt_dir)
    make_dir(ckpt_dir)
    payload = serialization.msgpack_serialize(serialization.to_state_dict(tree))
    final = path_for(ckpt_dir, step)
    write_atomic(final, MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)
    for old in list_steps(ckpt_dir)[:-keep] if keep > 0 else []:
        path_for(ckpt_dir, old).unlink(missing_ok=True)
    return final


def write_atomic(path: Path, data: bytes) -> None:
    """``path`` holds ``data`` or what it held before, whatever stops the write: a kill,
    a power cut, a full disk (the OSError is raised, the temporary file removed)."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    try:
        _write_durably(tmp, data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def _write_durably(tmp: Path, data: bytes) -> None:
    """``data`` into ``tmp``, flushed to the disk."""
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def make_dir(folder: Path) -> None:
    """``folder`` and its parents; a new one is made durable in its parent."""
    folder = Path(folder)
    if not folder.is_dir():
        folder.mkdir(parents=True, exist_ok=True)
        fsync_dir(folder.parent)


def fsync_dir(folder: Path) -> None:
    """Flush ``folder``'s entries (a rename, a new file) to the disk, where the
    filesystem allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform without directory handles
        return
    try:
        os.fsync(fd)
    except OSError as err:
        if err.errno not in (errno.EINVAL, errno.EBADF, errno.ENOTSUP):
            raise
    finally:
        os.close(fd)


def remove_temporaries(folder: Path) -> list[Path]:
    """Remove the temporary files an interrupted :func:`write_atomic` left in ``folder``
    (call it only as the folder's one writer); returns them."""
    if not Path(folder).is_dir():
        return []
    stale = [p for p in Path(folder).iterdir() if TEMPORARY.search(p.name) and p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


def list_steps(ckpt_dir: Path) -> list[int]:
    """Steps of the checkpoint files present, ascending (validity not checked)."""
    if not Path(ckpt_dir).is_dir():
        return []
    return sorted(int(m.group(1)) for p in Path(ckpt_dir).iterdir() if (m := PATTERN.match(p.name)))


def read(path: Path) -> dict:
    """The state dict stored in ``path``; CheckpointError if it is not a valid checkpoint."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path}: not an Anima checkpoint")
    head, _, payload = data[len(MAGIC):].partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != head:
        raise CheckpointError(f"{path}: checksum mismatch (truncated or corrupted)")
    return serialization.msgpack_restore(payload)


def load_latest(ckpt_dir: Path, warn: Callable[[str], None] | None = None,
                set_aside: bool = False) -> tuple[int, dict]:
    """(step, state dict) of the newest valid checkpoint; invalid newer ones are skipped
    with a message naming them. ``set_aside`` (for the run's writer) renames them to
    ``<name>.corrupt``, so that the checkpoints a resumed run writes do not rank below
    them when the last few are kept."""
    warn = warn or (lambda msg: print(msg, file=sys.stderr))
    for step in reversed(list_steps(ckpt_dir)):
        path = path_for(ckpt_dir, step)
        try:
            return step, read(path)
        except (CheckpointError, OSError, ValueError) as err:
            if set_aside:
                os.replace(path, path.with_name(path.name + CORRUPT))
                warn(f"skipping checkpoint {err}; set aside as {path.name + CORRUPT}")
            else:
                warn(f"skipping checkpoint {err}")
    raise CheckpointError(f"{ckpt_dir}: no valid checkpoint")


def restore(target: Any, state: dict) -> Any:
    """``state`` (from read/load_latest) given the structure of ``target``."""
    return serialization.from_state_dict(target, state)
