"""The sinks of a run's reports: TensorBoard, ``metrics.jsonl`` and the console line
read the same dict per report (the studio reads ``metrics.jsonl``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Callable


class Logger:
    def __init__(self, run_dir: Path, start_step: int, progress: Callable[[str], None]):
        from tensorboardX import SummaryWriter

        self.jsonl = run_dir / "metrics.jsonl"
        if start_step > 0 and self.jsonl.exists():  # drop reports after the checkpoint resumed
            keep = [ln for ln in self.jsonl.read_text().splitlines()
                    if ln.strip() and json.loads(ln).get("step", 0) <= start_step]
            self.jsonl.write_text("".join(ln + "\n" for ln in keep))
        self.writer = SummaryWriter(str(run_dir), purge_step=start_step or None, flush_secs=10)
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
                      f"length {row.get('Environment/Episode Length') or float('nan'):.0f}")

    def close(self) -> None:
        self.writer.close()


def duration(seconds: float) -> str:
    """``1h05m`` or ``4m07s``; ``?`` when not finite."""
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds)
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"
