"""Training runs of the workspace: ``anima train`` subprocesses and their metrics.

A run is ``runs/NAME/``, a run directory as ``anima train --run-dir`` writes it
(``spec.yaml``, ``metrics.jsonl``, ``checkpoints/``). :class:`Runs` starts
``sys.executable -P -m anima.cli train SPEC --run-dir runs/NAME [--steps N]
[--resume]`` (:func:`trainer_command`) with its output in ``runs/.logs/NAME.log``,
at most ``max_running`` at once, and reads a run's progress from its
``metrics.jsonl`` (one JSON object per report: ``step``, ``Perf/steps_per_s``,
``Environment/Cumulative Reward``, ...), read incrementally by :class:`MetricsReader`.

A trainer runs in a session (and process group) of its own, in its run directory,
and with ``-P``: no folder of the workspace is on its import path (a ``numpy.py``
there shadows nothing), and a Ctrl-C in the studio's terminal does not reach it.
Stopping it sends its group one SIGINT, once however often it is asked (a second
SIGINT would make the trainer stop at once, without its checkpoint); the trainer
checkpoints after its current iteration and exits.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

from anima.studio.workspace import PathRefused

LOGS = ".logs"  # runs/.logs/NAME.log: the trainer's output (a run directory must start empty)
METRICS = "metrics.jsonl"
UNREADABLE = {"error": "unreadable row"}
# the trainer's interpreter: -P keeps its working folder off the import path
PYTHON = (sys.executable, "-P")


class Busy(RuntimeError):
    """As many trainers as allowed are running already (HTTP 429)."""


def trainer_command(spec_path: Path, run_dir: Path, steps: int | None, resume: bool) -> list[str]:
    """The ``anima train`` command line of one run."""
    cmd = [*PYTHON, "-m", "anima.cli", "train", str(spec_path), "--run-dir", str(run_dir)]
    if steps is not None:
        cmd += ["--steps", str(int(steps))]
    if resume:
        cmd.append("--resume")
    return cmd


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
    """The workspace's runs and the trainers this server started (at most ``max_running``
    running at once)."""

    def __init__(self, root: Path, max_running: int | None = None):
        self.root = root
        self.max_running = max_running or os.cpu_count() or 1
        self.procs: dict[str, subprocess.Popen] = {}
        self.totals: dict[str, int] = {}  # --steps given to a trainer started here
        self.stopping: set[str] = set()   # runs whose trainer has had its SIGINT
        self.lock = threading.Lock()

    def status(self, name: str) -> str:
        proc = self.procs.get(name)
        return "running" if proc is not None and proc.poll() is None else "stopped"

    def running(self) -> list[str]:
        return [n for n in self.procs if self.status(n) == "running"]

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
            "stopping": status == "running" and name in self.stopping,  # asked, checkpointing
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
            if len(self.running()) >= self.max_running:
                raise Busy(f"{self.max_running} training(s) are running, as many as this studio "
                           f"runs at once: stop one first ({', '.join(self.running())})")
            run_dir = self.root / name
            run_dir.mkdir(parents=True, exist_ok=True)
            cmd = trainer_command(spec_path, run_dir, steps, resume)
            self.procs[name] = self._spawn(name, cmd, run_dir)
            self.stopping.discard(name)
            if steps is not None:
                self.totals[name] = int(steps)
            elif not resume:  # a resumed run keeps the total it had
                self.totals.pop(name, None)
            return {"name": name, "status": "running", "pid": self.procs[name].pid, "command": cmd}

    def _spawn(self, name: str, cmd: list[str], cwd: Path) -> subprocess.Popen:
        """Start ``cmd`` in ``cwd``, in a session of its own, its output appended to the
        run's log."""
        with open(self.log_path(name, create=True), "ab") as log:
            log.write(f"$ {' '.join(cmd)}\n".encode())
            log.flush()
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, cwd=str(cwd), env=env,
                                    start_new_session=True)

    def stop(self, name: str) -> bool:
        """Ask the run's trainer to checkpoint and stop: one SIGINT to its process group,
        the first time only (asking again changes nothing). False when it is not running."""
        with self.lock:
            proc = self.procs.get(name)
            if proc is None or proc.poll() is not None:
                return False
            if name not in self.stopping:
                self.stopping.add(name)
                with contextlib.suppress(ProcessLookupError):  # it has just exited
                    os.killpg(proc.pid, signal.SIGINT)
            return True

    def log_path(self, name: str, create: bool = False) -> Path:
        """``runs/.logs/NAME.log``; PathRefused when it (or ``.logs``) is a link leading
        elsewhere. ``create``: make ``.logs`` if it is missing."""
        logs = self.root / LOGS
        if create:
            logs.mkdir(exist_ok=True)
        path = logs / f"{name}.log"
        if Path(os.path.realpath(path)).parent != Path(os.path.realpath(self.root)) / LOGS:
            raise PathRefused(f"path: runs/{LOGS}/{name}.log leads out of runs/{LOGS} "
                              "(through a symbolic link)")
        return path

    def log_tail(self, name: str, chars: int = 4000) -> str:
        p = self.log_path(name)
        if not p.is_file():
            return ""
        with open(p, "rb") as f:
            f.seek(max(0, p.stat().st_size - chars))
            return f.read().decode("utf-8", "replace")

    def shutdown(self, wait_s: float = 10.0) -> list[str]:
        """Ask every running trainer to checkpoint and stop (:meth:`stop`: one SIGINT
        each), wait up to ``wait_s`` for them; the runs still running after."""
        live = {n: self.procs[n] for n in self.running() if self.stop(n)}
        deadline = time.monotonic() + wait_s
        for proc in live.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(max(0.0, deadline - time.monotonic()))
        return self.running()
