"""The sinks of a run's reports: TensorBoard, ``metrics.jsonl`` and the console line
read the same dict per report (the studio reads ``metrics.jsonl``).

Both files are written in the training's own thread, and an OSError writing either
names the file (:func:`naming`), so that a full disk stops the run in one line naming
it (:func:`anima.train.runner.disk_full_stops`). (tensorboardX's SummaryWriter writes
from a thread of its own, where a failed write is a traceback, and the training then
hangs on the writer's full queue.)

A resumed run drops the reports written after the step it resumed from (from
metrics.jsonl, rewritten atomically, and from TensorBoard by ``purge_step``), so
that no report step is missing or repeated; a last line torn by a kill is
dropped too, and said so.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
import time
from pathlib import Path
from typing import Callable

from anima.ppo import checkpoint


class Logger:
    """The sinks of ``run_dir``, from ``start_step``; ``resumed``: an earlier attempt
    may have reported past it. ``note`` says what a resume dropped."""

    def __init__(self, run_dir: Path, start_step: int, resumed: bool,
                 progress: Callable[[str], None], note: Callable[[str], None]):
        self.jsonl = run_dir / "metrics.jsonl"
        if resumed and self.jsonl.exists():
            keep_reports_until(self.jsonl, start_step, note)
        self.events = EventFile(run_dir, purge_step=start_step if resumed else None)
        self.progress = progress
        self.last_reward = float("nan")

    def write(self, row: dict, total: int) -> None:
        """One report: every "Group/name" scalar to TensorBoard, the row to metrics.jsonl,
        and the progress line (steps, rate, ETA, latest reward, episode length)."""
        step = row["step"]
        with naming(self.events.path):
            for k, v in row.items():
                if "/" in k and v is not None:
                    self.events.add_scalar(k, v, step, row["wall_time"])
            self.events.sync()  # TensorBoard shows each report once it is written
        with naming(self.jsonl), open(self.jsonl, "a") as f:
            f.write(json.dumps(row) + "\n")
        reward = row.get("Environment/Cumulative Reward")
        if reward is not None:
            self.last_reward = reward
        rate = row["Perf/steps_per_s"] or 0.0
        eta = (total - step) / rate if rate > 0 else float("inf")
        self.progress(f"step {step:,}/{total:,} ({100 * step / total:.0f}%)  {rate:,.0f} steps/s  "
                      f"ETA {duration(eta)}  reward {self.last_reward:.3f}  "
                      f"length {row.get('Environment/Episode Length') or float('nan'):.0f}"
                      + (f"  locks {row['Locks/strength']:.2f}" if "Locks/strength" in row else ""))

    def sync(self) -> None:
        """Flush both files to the disk (before a checkpoint: a power cut then loses no
        report the checkpoint counts)."""
        with naming(self.events.path):
            self.events.sync()
        if self.jsonl.exists():
            with naming(self.jsonl), open(self.jsonl, "rb") as f:
                os.fsync(f.fileno())

    def close(self) -> None:
        with naming(self.events.path):
            self.events.close()


@contextlib.contextmanager
def naming(path: Path):
    """An OSError raised in the block names ``path`` (a write or a flush that fails
    names no file of its own)."""
    try:
        yield
    except OSError as err:
        if err.filename is None:
            err.filename = str(path)
        raise


class EventFile:
    """A new TensorBoard event file in ``run_dir``, named as TensorBoard's writers name
    theirs, appended to in the caller's thread by tensorboardX's RecordWriter (the one
    SummaryWriter's own thread uses), each event as SummaryWriter writes it.
    ``purge_step``: TensorBoard hides the events of the run's earlier files from that
    step on (a resume's)."""

    def __init__(self, run_dir: Path, purge_step: int | None):
        from tensorboardX.proto.event_pb2 import Event, SessionLog
        from tensorboardX.record_writer import RecordWriter

        self.path = new_event_path(run_dir)
        self.records = RecordWriter(str(self.path))
        self.add(Event(wall_time=time.time(), file_version="brain.Event:2"))
        if purge_step is not None:
            self.add(Event(wall_time=time.time(), step=purge_step,
                           session_log=SessionLog(status=SessionLog.START)))

    def add_scalar(self, tag: str, value: float, step: int, wall_time: float) -> None:
        from tensorboardX.proto.event_pb2 import Event
        from tensorboardX.summary import scalar

        self.add(Event(wall_time=wall_time, step=step, summary=scalar(tag, value)))

    def add(self, event) -> None:
        self.records.write(event.SerializeToString())

    def sync(self) -> None:
        """Write what is buffered and fsync it (RecordWriter's flush)."""
        self.records.flush()

    def close(self) -> None:
        self.records.close()


def new_event_path(run_dir: Path) -> Path:
    """``events.out.tfevents.SECONDS.HOST`` as TensorBoard's writers name it, with a
    ``.N`` after it when an earlier attempt started in the same second (its writer opens
    the file anew, which would empty that attempt's file). The run's lock makes this
    process its only writer, so a free name stays free."""
    name = f"events.out.tfevents.{int(time.time())}.{socket.gethostname()}"
    path, n = run_dir / name, 0
    while path.exists():
        n += 1
        path = run_dir / f"{name}.{n}"
    return path


def keep_reports_until(jsonl: Path, step: int, note: Callable[[str], None]) -> None:
    """Rewrite ``jsonl`` (atomically) with its reports up to ``step``. Lines that are
    not whole JSON objects (the last one, torn by a kill mid-write) are dropped, said
    in one line."""
    lines = [ln for ln in jsonl.read_bytes().split(b"\n") if ln.strip()]
    rows = [(ln, row) for ln in lines if (row := _row(ln)) is not None]
    if len(rows) < len(lines):
        note(f"{jsonl}: dropped {len(lines) - len(rows)} torn line(s) (a write cut short), "
             f"kept the {len(rows)} whole ones")
    kept = b"".join(ln + b"\n" for ln, row in rows if row.get("step", 0) <= step)
    checkpoint.write_atomic(jsonl, kept)


def _row(line: bytes) -> dict | None:
    """The report a line holds; None if it is not a whole JSON object."""
    try:
        row = json.loads(line)
    except ValueError:
        return None
    return row if isinstance(row, dict) else None


def duration(seconds: float) -> str:
    """``1h05m`` or ``4m07s``; ``?`` when not finite."""
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds)
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"
