"""The sinks of a run's reports: TensorBoard, ``metrics.jsonl`` and the console line
read the same dict per report (the studio reads ``metrics.jsonl``).

A resumed run drops the reports written after the step it resumed from (from
metrics.jsonl, rewritten atomically, and from TensorBoard by ``purge_step``), so
that no report step is missing or repeated; a last line torn by a kill is
dropped too, and said so.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Callable

from anima.ppo import checkpoint


class Logger:
    """The sinks of ``run_dir``, from ``start_step``; ``resumed``: an earlier attempt
    may have reported past it. ``note`` says what a resume dropped."""

    def __init__(self, run_dir: Path, start_step: int, resumed: bool,
                 progress: Callable[[str], None], note: Callable[[str], None]):
        from tensorboardX import SummaryWriter

        self.jsonl = run_dir / "metrics.jsonl"
        if resumed and self.jsonl.exists():
            keep_reports_until(self.jsonl, start_step, note)
        self.writer = SummaryWriter(str(run_dir), purge_step=start_step if resumed else None,
                                    flush_secs=10)
        self.progress = progress
        self.last_reward = float("nan")

    def write(self, row: dict, total: int) -> None:
        """One report: every "Group/name" scalar to TensorBoard, the row to metrics.jsonl,
        and the progress line (steps, rate, ETA, latest reward, episode length)."""
        step = row["step"]
        for k, v in row.items():
            if "/" in k and v is not None:
                self.writer.add_scalar(k, v, step, walltime=row["wall_time"])
        with open(self.jsonl, "a") as f:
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
        self.writer.flush()
        if self.jsonl.exists():
            with open(self.jsonl, "rb") as f:
                os.fsync(f.fileno())

    def close(self) -> None:
        self.writer.close()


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
