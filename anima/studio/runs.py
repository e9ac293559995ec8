"""Training runs of the workspace: ``anima train`` subprocesses and their metrics.

A run is ``runs/NAME/`` (a run directory, DESIGN §6). :class:`Runs` starts
``sys.executable -m anima.cli train SPEC --run-dir runs/NAME [--steps N]
[--resume]`` with its output in ``runs/.logs/NAME.log``, stops it with SIGINT
(the trainer checkpoints after the current iteration), and reads
``metrics.jsonl`` incrementally (:class:`MetricsReader`).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

LOGS = ".logs"  # runs/.logs/NAME.log: the trainer's output (a run directory must start empty)


def read_rows(path: Path, since: int = 0) -> tuple[list[dict], int]:
    """Rows of a metrics.jsonl after index ``since`` (complete lines only), and the row count."""
    if not path.is_file():
        return [], 0
    rows = []
    n = 0
    with open(path, "rb") as f:
        data = f.read()
    for line in data.split(b"\n")[:-1]:  # the last piece has no newline yet: still being written
        if not line.strip():
            continue
        if n >= since:
            try:
                rows.append(json.loads(line))
            except ValueError:
                rows.append({"error": "unreadable row"})
        n += 1
    return rows, n


class MetricsReader:
    """Reads new complete rows of a metrics.jsonl since the last call (by byte offset).
    A file that shrank (a resumed run drops the rows after its checkpoint) starts over:
    ``poll`` then returns reset=True and every row."""

    def __init__(self, path: Path, since: int = 0):
        self.path = path
        self.offset = 0
        self.count = 0
        self.skip = max(0, since)

    def poll(self) -> tuple[list[dict], bool]:
        try:
            size = self.path.stat().st_size
        except OSError:
            return [], False
        reset = False
        if size < self.offset:
            self.offset, self.count, self.skip, reset = 0, 0, 0, True
        if size == self.offset:
            return [], reset
        with open(self.path, "rb") as f:
            f.seek(self.offset)
            data = f.read(size - self.offset)
        end = data.rfind(b"\n")
        if end < 0:
            return [], reset
        self.offset += end + 1
        rows = []
        for line in data[:end].split(b"\n"):
            if not line.strip():
                continue
            if self.count >= self.skip:
                try:
                    rows.append(json.loads(line))
                except ValueError:
                    rows.append({"error": "unreadable row"})
            self.count += 1
        return rows, reset


class Runs:
    """The workspace's runs and the trainers this server started."""

    def __init__(self, root: Path):
        self.root = root
        self.procs: dict[str, subprocess.Popen] = {}
        self.totals: dict[str, int] = {}  # --steps given to a trainer started here
        self.lock = threading.Lock()

    def status(self, name: str) -> str:
        proc = self.procs.get(name)
        return "running" if proc is not None and proc.poll() is None else "stopped"

    def info(self, name: str) -> dict:
        d = self.root / name
        rows, n = read_rows(d / "metrics.jsonl", 0)
        last = rows[-1] if rows else {}
        ckpts = sorted(p.name for p in (d / "checkpoints").glob("*")) if (d / "checkpoints").is_dir() else []
        proc = self.procs.get(name)
        status = self.status(name)
        step, rate = last.get("step"), last.get("Perf/steps_per_s")
        total = self.totals.get(name) or self._total_from_log(name)
        eta = None
        if status == "running" and total and step is not None and rate:
            eta = max(0.0, (total - step) / rate)
        return {
            "name": name,
            "status": status,
            "step": step,
            "steps_total": total,
            "eta_s": eta,
            "reward": last.get("Environment/Cumulative Reward"),
            "steps_per_s": rate,
            "metrics_rows": n,
            "has_checkpoint": bool(ckpts),
            "has_spec": (d / "spec.yaml").is_file(),
            "returncode": None if proc is None else proc.poll(),
        }

    def names(self) -> list[str]:
        out = []
        for p in sorted(self.root.iterdir()):
            if p.is_dir() and not p.is_symlink() and not p.name.startswith("."):
                out.append(p.name)
        return out

    def start(self, name: str, spec_path: Path, steps: int | None, resume: bool) -> dict:
        with self.lock:
            if self.status(name) == "running":
                raise RuntimeError(f"run {name!r} is already running")
            run_dir = self.root / name
            run_dir.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, "-m", "anima.cli", "train", str(spec_path), "--run-dir", str(run_dir)]
            if steps is not None:
                cmd += ["--steps", str(int(steps))]
            if resume:
                cmd.append("--resume")
            (self.root / LOGS).mkdir(exist_ok=True)
            log = open(self.log_path(name), "ab")
            log.write(f"$ {' '.join(cmd)}\n".encode())
            log.flush()
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            try:
                proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, cwd=str(self.root.parent), env=env)
            finally:
                log.close()
            self.procs[name] = proc
            if steps is not None:
                self.totals[name] = int(steps)
            else:
                self.totals.pop(name, None)
            return {"name": name, "status": "running", "pid": proc.pid, "command": cmd}

    def stop(self, name: str) -> bool:
        proc = self.procs.get(name)
        if proc is None or proc.poll() is not None:
            return False
        proc.send_signal(signal.SIGINT)
        return True

    def _total_from_log(self, name: str) -> int | None:
        """The step count the trainer aims at, from its last progress line ("step 4,096/8,192")."""
        found = re.findall(r"step ([\d,]+)/([\d,]+)", self.log_tail(name, 2000))
        return int(found[-1][1].replace(",", "")) if found else None

    def log_path(self, name: str) -> Path:
        return self.root / LOGS / f"{name}.log"

    def log_tail(self, name: str, chars: int = 4000) -> str:
        p = self.log_path(name)
        if not p.is_file():
            return ""
        with open(p, "rb") as f:
            f.seek(max(0, p.stat().st_size - chars))
            return f.read().decode("utf-8", "replace")

    def shutdown(self, wait_s: float = 10.0) -> None:
        """SIGINT every trainer still running (each checkpoints), wait a little for them."""
        live = [p for p in self.procs.values() if p.poll() is None]
        for p in live:
            p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + wait_s
        for p in live:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
