"""Training runs of the workspace: ``anima train`` subprocesses and their metrics.

A run is ``runs/NAME/``, a run directory as ``anima train --run-dir`` writes it
(``spec.yaml``, ``metrics.jsonl``, ``checkpoints/``). :class:`Runs` starts
``sys.executable -m anima.cli train SPEC --run-dir runs/NAME [--steps N]
[--resume]`` with its output in ``runs/.logs/NAME.log``, stops it with SIGINT
(the trainer checkpoints after the current iteration), and reads a run's
progress from its ``metrics.jsonl`` (one JSON object per report: ``step``,
``Perf/steps_per_s``, ``Environment/Cumulative Reward``, ...), read
incrementally by :class:`MetricsReader`.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

LOGS = ".logs"  # runs/.logs/NAME.log: the trainer's output (a run directory must start empty)
METRICS = "metrics.jsonl"
UNREADABLE = {"error": "unreadable row"}


def _row(line: bytes) -> dict:
    try:
        return json.loads(line)
    except ValueError:
        return dict(UNREADABLE)


def _complete_lines(data: bytes) -> list[bytes]:
    """The non-empty lines of ``data`` that end with a newline (the last piece without
    one is still being written)."""
    return [line for line in data.split(b"\n")[:-1] if line.strip()]


def read_rows(path: Path, since: int = 0) -> tuple[list[dict], int]:
    """Rows of a metrics.jsonl after index ``since`` (complete lines only), and the row count."""
    if not path.is_file():
        return [], 0
    lines = _complete_lines(path.read_bytes())
    return [_row(line) for line in lines[since:]], len(lines)


def last_row(path: Path) -> tuple[dict, int]:
    """The last complete row of a metrics.jsonl (``{}`` when there is none), and the row count."""
    lines = _complete_lines(path.read_bytes()) if path.is_file() else []
    return (_row(lines[-1]) if lines else {}), len(lines)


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
        reset = size < self.offset
        if reset:
            self.offset, self.count, self.skip = 0, 0, 0
        if size == self.offset:
            return [], reset
        with open(self.path, "rb") as f:
            f.seek(self.offset)
            data = f.read(size - self.offset)
        end = data.rfind(b"\n")
        if end < 0:
            return [], reset
        self.offset += end + 1
        lines = _complete_lines(data[:end + 1])
        first = max(0, self.skip - self.count)
        self.count += len(lines)
        return [_row(line) for line in lines[first:]], reset


def spec_steps(spec_file: Path) -> int | None:
    """The steps a run's ``spec.yaml`` trains for: its ``training`` section resolved as
    the trainer resolves it (its preset's steps unless it sets its own); None when the
    file is missing or unreadable."""
    from anima import spec as spec_lib
    from anima.errors import UsageError
    from anima.ppo.learner import resolve

    try:
        data = yaml.safe_load(spec_file.read_text(encoding="utf-8"))
        training = data.get("training") if isinstance(data, dict) else None
        return resolve(spec_lib.Training.model_validate(training or {})).steps
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ValueError, UsageError):
        return None  # a missing or broken file: the total is unknown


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

    def steps_total(self, name: str) -> int | None:
        """The step count the run trains to: the ``steps`` this server started it with,
        else its spec's."""
        return self.totals.get(name) or spec_steps(self.root / name / "spec.yaml")

    def info(self, name: str) -> dict:
        """The run's progress, read from its metrics.jsonl (the latest report)."""
        d = self.root / name
        last, n = last_row(d / METRICS)
        proc = self.procs.get(name)
        returncode = None if proc is None else proc.poll()
        status = self.status(name)
        step, rate = last.get("step"), last.get("Perf/steps_per_s")
        total = self.steps_total(name)
        reached = total is not None and step is not None and step >= total
        eta = None
        if status == "running" and total and step is not None and rate:
            eta = max(0.0, (total - step) / rate)
        return {
            "name": name,
            "status": status,
            "finished": status == "stopped" and (reached or returncode == 0),  # 0: trained to the end
            "step": step,
            "steps_total": total,
            "eta_s": eta,
            "reward": last.get("Environment/Cumulative Reward"),
            "steps_per_s": rate,
            "metrics_rows": n,
            "has_checkpoint": (d / "checkpoints").is_dir() and any((d / "checkpoints").iterdir()),
            "has_spec": (d / "spec.yaml").is_file(),
            "returncode": returncode,
        }

    def names(self) -> list[str]:
        return [p.name for p in sorted(self.root.iterdir())
                if p.is_dir() and not p.is_symlink() and not p.name.startswith(".")]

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
            self.procs[name] = self._spawn(name, cmd)
            if steps is not None:
                self.totals[name] = int(steps)
            elif not resume:  # a resumed run keeps the total it had
                self.totals.pop(name, None)
            return {"name": name, "status": "running", "pid": self.procs[name].pid, "command": cmd}

    def _spawn(self, name: str, cmd: list[str]) -> subprocess.Popen:
        """Start ``cmd`` in the workspace, its output appended to the run's log."""
        (self.root / LOGS).mkdir(exist_ok=True)
        with open(self.log_path(name), "ab") as log:
            log.write(f"$ {' '.join(cmd)}\n".encode())
            log.flush()
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, cwd=str(self.root.parent), env=env)

    def stop(self, name: str) -> bool:
        proc = self.procs.get(name)
        if proc is None or proc.poll() is not None:
            return False
        proc.send_signal(signal.SIGINT)
        return True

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
