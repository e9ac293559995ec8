"""Checkpoints: atomic, checksummed, the last K kept, corrupt ones skipped.

A checkpoint is one file ``checkpoints/step_<step:012d>.ckpt``: a magic line,
the SHA-256 of the payload, then the payload (flax msgpack of a pytree of
arrays and numbers). It is written to a temporary file in the same folder,
flushed, fsynced and renamed, so a reader never sees half a checkpoint; a
truncated or corrupted file fails its checksum and is skipped with a message
naming it.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from pathlib import Path
from typing import Any, Callable

from flax import serialization

MAGIC = b"ANIMA-CKPT-1\n"
PATTERN = re.compile(r"step_(\d{12})\.ckpt$")


class CheckpointError(ValueError):
    """No valid checkpoint could be read."""


def path_for(ckpt_dir: Path, step: int) -> Path:
    return Path(ckpt_dir) / f"step_{step:012d}.ckpt"


def save(ckpt_dir: Path, step: int, tree: Any, keep: int = 3) -> Path:
    """Write ``tree`` atomically as the checkpoint of ``step``; keep the last ``keep``."""
    ckpt_dir = Path(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    payload = serialization.msgpack_serialize(serialization.to_state_dict(tree))
    final = path_for(ckpt_dir, step)
    tmp = final.with_suffix(f".tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, final)
    for old in list_steps(ckpt_dir)[:-keep] if keep > 0 else []:
        path_for(ckpt_dir, old).unlink(missing_ok=True)
    return final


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


def load_latest(ckpt_dir: Path, warn: Callable[[str], None] | None = None) -> tuple[int, dict]:
    """(step, state dict) of the newest valid checkpoint; invalid newer ones are skipped
    with a message naming them."""
    warn = warn or (lambda msg: print(msg, file=sys.stderr))
    for step in reversed(list_steps(ckpt_dir)):
        try:
            return step, read(path_for(ckpt_dir, step))
        except (CheckpointError, OSError, ValueError) as err:
            warn(f"skipping checkpoint {err}")
    raise CheckpointError(f"{ckpt_dir}: no valid checkpoint")


def restore(target: Any, state: dict) -> Any:
    """``state`` (from read/load_latest) given the structure of ``target``."""
    return serialization.from_state_dict(target, state)
