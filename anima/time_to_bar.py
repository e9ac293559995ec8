"""Time to skill: the decisions and the training wall-clock a spec needs to meet its bar.

:func:`measure` trains a spec and, every N decisions, evaluates the checkpoint as
``anima eval RUN --sweep LABEL`` does (LABEL: the spec's steered scalar,
:func:`anima.bars.sweep_label`; 16 ten-second episodes) and judges it with the bar of
docs/results.md (:func:`anima.bars.judge`). It stops at the first evaluation that meets
the bar, or at M decisions (or, given a point to give up at, there: the learning rate
still decays over M), and reports the decisions and the training wall-clock at
that evaluation, the evaluations' time apart, and the machine's cores.
``benchmarks/time_to_bar.py`` is its command line; an ``anima sweep`` trial with
``until_bar`` runs it in place of a plain training (docs/sweeps.md).

The training is the one ``anima train --steps M`` does, cut at each evaluation point: the
runner's loop (:class:`anima.train.runner.Run`) is stopped there with a checkpoint and
continued in the same process, so the learner is compiled once and the parameters are
those of an uninterrupted run (the learning rate decays linearly over M: M is part of
what is measured). The training clock runs from before the run is set up until each
checkpoint and stops during the evaluations.

A measurement resumes: :func:`measure` on the same run directory continues from its
newest checkpoint and its log, RUN/time_to_bar.jsonl (one JSON object a line, each
appended whole and synced: "start" per process, "checkpoint" with the training clock at
each checkpoint, "eval" per evaluation); a finished one only returns its report.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from anima.bars import judge, problem, sweep_label
from anima.errors import UsageError

LOG = "time_to_bar.jsonl"
EVERY = 500_000          # decisions between evaluations
MAX_STEPS = 10_000_000   # decisions at most (the learning rate's linear decay spans them)
EPISODES = 16            # evaluation: simulations (one per swept value), as docs/results.md
SECONDS = 10.0           # ... of simulated time each


@dataclass(frozen=True)
class Trial:
    """What one measurement measures; a resumed one must be given the same."""

    name: str                    # the bar's name (anima.bars.judge dispatches on it)
    spec_file: Path
    seed: int | None = None
    every: int = EVERY
    max_steps: int = MAX_STEPS
    sets: dict = field(default_factory=dict)   # dotted path -> value
    episodes: int = EPISODES
    seconds: float = SECONDS
    bar_spec: Path | None = None  # the spec the bar reads (a speed bar's range); None: spec_file
    give_up: int | None = None    # decisions after which an unmet bar ends it; None: max_steps

    def settings(self) -> dict:
        """The settings a resume must match (the log's "start" records hold them). Not
        ``give_up``: it ends the same training earlier, so a measurement that gave up
        can be continued further."""
        return {"preset": self.name, "seed": self.seed, "every": self.every,
                "max_steps": self.max_steps, "set": self.sets, "episodes": self.episodes,
                "seconds": self.seconds}

    @property
    def last_step(self) -> int:
        """The decisions it trains at most: ``give_up``, else ``max_steps``."""
        return self.max_steps if self.give_up is None else min(self.give_up, self.max_steps)


# -- the pieces: spec, evaluation, log ------------------------------------------------

def load_spec(trial: Trial):
    """The trial's spec: the file with ``trial.sets`` applied; UsageError in one line."""
    from anima import spec as spec_lib
    from anima.spec.errors import SpecError
    from anima.sweep.file import apply, parse_path

    try:
        data = spec_lib.read_yaml(trial.spec_file.read_text(encoding="utf-8")) or {}
        for key, value in trial.sets.items():
            apply(data, parse_path(key), value, trial.spec_file.name)
        return spec_lib.from_dict(data, trial.spec_file.resolve().parent)
    except SpecError as err:
        raise UsageError(f"{trial.spec_file}{' with --set' if trial.sets else ''}: {err}") \
            from None


def load_bar_spec(trial: Trial):
    """The spec the trial's bar reads, as its file has it; UsageError in one line."""
    from anima import spec as spec_lib

    path = trial.bar_spec or trial.spec_file
    try:
        return spec_lib.load(path)
    except spec_lib.SpecError as err:
        raise UsageError(f"{path}: {err}") from None


def evaluate_checkpoint(run_dir: Path, trial: Trial, spec) -> dict:
    """``anima eval RUN --json [--sweep LABEL]`` of the run's newest checkpoint."""
    from anima import evaluate, policy

    pol = policy.load(run_dir)
    return evaluate.evaluate(pol, episodes=trial.episodes, seconds=trial.seconds,
                             sweep=sweep_label(spec))


def read_log(path: Path) -> list[dict]:
    """The log's records; a torn last line (a kill mid-write) is cut off the file."""
    if not path.exists():
        return []
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):  # never synced whole: drop it
        data = data[:data.rfind(b"\n") + 1]
        with open(path, "r+b") as f:
            f.truncate(len(data))
    return [json.loads(line) for line in data.decode().splitlines() if line.strip()]


def peek_log(path: Path) -> list[dict]:
    """The log's whole records, read only (a reader beside the writer: a torn last
    line is left alone)."""
    try:
        lines = path.read_bytes().decode(errors="replace").split("\n")[:-1]
    except OSError:
        return []
    return [json.loads(line) for line in lines if line.strip()]


def append(path: Path, record: dict) -> None:
    """One record, written whole in one append and synced."""
    line = (json.dumps(record) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def cores() -> dict:
    return {"cpu_count": os.cpu_count(), "affinity": len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity") else os.cpu_count()}


# -- the report --------------------------------------------------------------------

def current(records: list[dict]) -> list[dict]:
    """The evaluations that count: those of steps a later resume did not go back past
    (a resume from an older checkpoint, the newer one corrupt, trains them again)."""
    evals: list[dict] = []
    for r in records:
        if r["event"] == "start":
            evals = [e for e in evals if e["step"] <= r["step"]]
        elif r["event"] == "eval":
            evals.append(r)
    return evals


def report(records: list[dict], trial: Trial) -> dict:
    """The measurement's result from its log: the first evaluation that met the bar."""
    evals = current(records)
    met = next((r for r in evals if r["ok"]), None)
    upto = evals if met is None else evals[:evals.index(met) + 1]
    starts = [r for r in records if r["event"] == "start"]
    machines = [dict(t) for t in {tuple(sorted(r["cores"].items())) for r in starts}]
    last = met or (evals[-1] if evals else None)
    return {**trial.settings(), "give_up": trial.give_up, "last_step": trial.last_step,
            "met": met is not None,
            "step": None if met is None else met["step"],
            "train_s": None if last is None else last["train_s"],
            "trained_to": None if last is None else last["step"],
            "eval_s": sum(r["eval_s"] for r in upto), "evaluations": len(upto),
            "bar": None if last is None else last["bar"],
            "measured": None if last is None else last["measured"],
            "cores": starts[-1]["cores"] if starts else cores(),
            **({"machines": machines} if len(machines) > 1 else {}),
            "evals": [{k: r[k] for k in ("step", "train_s", "eval_s", "ok", "measured")}
                      for r in evals]}


def report_line(out: dict) -> str:
    c = out["cores"]
    where = f"{c['cpu_count']} cores, {c['affinity']} usable"
    if out["trained_to"] is None:
        return f"{out['preset']}: no evaluation yet"
    evals = f"evaluations {out['eval_s'] / 60:.1f} min ({out['evaluations']})"
    if out["met"]:
        return (f"{out['preset']} seed {out['seed']}: met its bar ({out['bar']}) at "
                f"{out['step']:,} decisions, {out['train_s'] / 60:.1f} min of training "
                f"({where}); {evals}; {out['measured']}")
    return (f"{out['preset']} seed {out['seed']}: bar ({out['bar']}) not met by "
            f"{out['trained_to']:,} decisions, {out['train_s'] / 60:.1f} min of training "
            f"({where}); {evals}; last: {out['measured']}")


def latest(run_dir: Path) -> dict | None:
    """The newest evaluation that counts in a run's log, read only (None: none yet)."""
    evals = current(peek_log(Path(run_dir) / LOG))
    return evals[-1] if evals else None


def verdict(rec: dict) -> str:
    """One evaluation record in a few words."""
    return (f"eval at {rec['step']:,}: {'meets the bar' if rec['ok'] else 'falls short'} "
            f"({rec['measured']})")


# -- the one impure loop -------------------------------------------------------------

class Clock:
    """Training wall-clock: ``base`` (earlier processes) plus this process's segments."""

    def __init__(self, base: float = 0.0):
        self.base, self.since = base, None

    def start(self) -> None:
        self.since = time.perf_counter()

    def stop(self) -> None:
        self.base, self.since = self.read(), None

    def read(self) -> float:
        return self.base + (time.perf_counter() - self.since if self.since is not None else 0.0)


def measure(trial: Trial, run_dir: Path, *, progress: Callable[[str], None] | None = None,
            report_steps: int | None = None, checkpoint_steps: int | None = None,
            checkpoint_seconds: float | None = None, backend: str | None = None) -> dict:
    """Train and evaluate until the bar is met or ``trial.last_step``; the report.

    Resumes ``run_dir`` when it holds a run (its spec snapshot). The runner is driven
    directly (:class:`anima.train.runner.Run`): one ``loop`` per evaluation point, each
    ending in a checkpoint, then the evaluation with the clock stopped. The reports,
    checkpoints and ``backend`` are ``anima train``'s where not given. A signal stops the
    training at a checkpoint and raises KeyboardInterrupt: the same call resumes.
    """
    from anima.train import rundir, runner

    progress = progress or (lambda line: print(line, flush=True))
    run_dir = Path(run_dir)
    log = run_dir / LOG
    records = read_log(log)
    _check_same(records, trial, log)
    if finished(before := report(records, trial)):
        return before  # measured already
    spec, bar_spec = load_spec(trial), load_bar_spec(trial)
    if (why := problem(trial.name, spec)) is not None:
        raise UsageError(f"{trial.name!r} {why}")
    backend = backend or spec.physics.backend
    cadence = _cadence(report_steps, checkpoint_steps, checkpoint_seconds)
    resume = (run_dir / "spec.yaml").is_file()
    clock = Clock()
    clock.start()
    last_eval = {"line": "no evaluation yet"}
    with rundir.held(run_dir, resume), runner.disk_full_stops(run_dir):
        start = rundir.start(run_dir, spec, backend, resume, steps=trial.max_steps,
                             envs=None, seed=trial.seed, note=runner.note)
        clock.base = _clock_at(records, start.step, log)
        run = _timed_run(runner.Run, log, clock)(spec, run_dir, start, backend, runner.KEEP,
                                                 _with_verdict(progress, last_eval),
                                                 resumed=resume)
        # logged once the run has its spec.yaml: a process killed before that leaves the
        # folder as a fresh run finds it
        append(log, {"event": "start", "step": start.step, "time": time.time(),
                     "cores": cores(), **trial.settings()})
        evals = [r for r in current(records) if r["step"] <= start.step]
        if evals:
            last_eval["line"] = verdict(evals[-1])
        last = min(trial.last_step, run.total)
        try:
            while True:
                if _evaluation_due(evals, run.step, last, trial.every):
                    rec = _evaluate_at(run.step, run_dir, trial, spec, bar_spec, clock)
                    _record(rec, log, evals, last_eval, progress)
                    if rec["ok"]:
                        break
                if run.step >= last:
                    break
                out = run.loop(min(_next_point(evals, trial.every), last), *cadence)
                if out["signal"] is not None:
                    raise KeyboardInterrupt  # checkpointed: the same call resumes
        finally:
            run.close()
    return report(read_log(log), trial)


def _record(rec: dict, log: Path, evals: list[dict], last_eval: dict,
            progress: Callable[[str], None]) -> None:
    """One evaluation's record: appended to the log and to ``evals``, the progress
    line's latest verdict, and said."""
    append(log, rec)
    evals.append(rec)
    last_eval["line"] = verdict(rec)
    progress(f"time_to_bar: {last_eval['line']} (evaluated in {rec['eval_s']:.0f} s; "
             f"{rec['train_s'] / 60:.1f} min of training)")


def _evaluation_due(evals: list[dict], step: int, last: int, every: int) -> bool:
    """Whether the run at ``step`` is evaluated now: not yet at this step, and at the
    last step or past the next evaluation point."""
    if evals and evals[-1]["step"] == step:
        return False
    return step >= last or (step > 0 and step >= _next_point(evals, every))


def _cadence(report_steps: int | None, checkpoint_steps: int | None,
             checkpoint_seconds: float | None) -> tuple:
    """(report steps, checkpoint steps, checkpoint seconds): ``anima train``'s where not given."""
    from anima.train import runner

    return (runner.REPORT_STEPS if report_steps is None else report_steps,
            runner.CHECKPOINT_STEPS if checkpoint_steps is None else checkpoint_steps,
            runner.CHECKPOINT_SECONDS if checkpoint_seconds is None else checkpoint_seconds)


def _with_verdict(progress: Callable[[str], None], last_eval: dict) -> Callable[[str], None]:
    """The runner's progress lines, each report followed by the latest verdict."""
    def show(line: str) -> None:
        if line.startswith("stopped (stop_at)"):
            return  # an evaluation point, not an interruption
        progress(f"{line}  | {last_eval['line']}" if line.startswith("step ") else line)
    return show


def _timed_run(run_class, log: Path, clock: Clock):
    """``run_class`` (the runner's Run), each checkpoint noting in the log the training
    clock it counts."""
    class Timed(run_class):
        def save(self) -> None:
            super().save()
            append(log, {"event": "checkpoint", "step": self.step, "train_s": clock.read()})
    return Timed


def _evaluate_at(step: int, run_dir: Path, trial: Trial, spec, bar_spec, clock: Clock) -> dict:
    """The "eval" record of the checkpoint at ``step``: evaluated and judged with the
    training clock stopped."""
    clock.stop()
    t0 = time.perf_counter()
    result = evaluate_checkpoint(run_dir, trial, spec)
    bar, measured, ok = judge(trial.name, result, bar_spec)
    if ok is None:
        raise UsageError(f"{trial.name}: has no bar to meet ({bar}): "
                         "docs/results.md judges it by eye")
    rec = {"event": "eval", "step": step, "train_s": clock.read(),
           "eval_s": time.perf_counter() - t0, "ok": bool(ok), "bar": bar,
           "measured": measured, "result": result}
    clock.start()
    return rec


def finished(report: dict) -> bool:
    """Whether a measurement's report is final: its bar met, or its steps trained (to
    where it gives up, if it does)."""
    return report["met"] or (report["trained_to"] or 0) >= report["last_step"]


def check_log(run_dir: Path, trial: Trial) -> None:
    """``run_dir`` holds nothing, or a measurement of ``trial``'s settings; UsageError
    (one line) for a training without a log or a log of other settings."""
    from anima.ppo import checkpoint

    log = Path(run_dir) / LOG
    if not log.exists() and checkpoint.list_steps(Path(run_dir) / "checkpoints"):
        raise UsageError(f"{run_dir} was trained without measuring its time to the bar "
                         f"(no {LOG}): choose a new run directory")
    _check_same(peek_log(log), trial, log)


def _next_point(evals: list[dict], every: int) -> int:
    """The evaluation point after the last evaluation: the next multiple of ``every``."""
    last = evals[-1]["step"] if evals else 0
    return (last // every + 1) * every


def _clock_at(records: list[dict], step: int, log: Path) -> float:
    """The training clock of the checkpoint a resume starts from (0 for a fresh run)."""
    if step == 0:
        return 0.0
    marks = [r for r in records if r["event"] in ("checkpoint", "eval") and r["step"] <= step]
    if not marks:
        raise UsageError(f"{log}: no record of the training time to step {step:,} (not a "
                         "time_to_bar run directory?): choose a new run directory")
    at = max(r["step"] for r in marks)
    if at != step:
        print(f"{log}: no record at step {step:,}: its training clock is taken from "
              f"step {at:,}", file=sys.stderr)
    return [r for r in marks if r["step"] == at][-1]["train_s"]


def _check_same(records: list[dict], trial: Trial, log: Path) -> None:
    starts = [r for r in records if r["event"] == "start"]
    if not starts:
        return
    first = {k: starts[0].get(k) for k in trial.settings()}
    given = json.loads(json.dumps(trial.settings()))  # as the log holds it
    for key, value in given.items():
        if first[key] != value:
            raise UsageError(f"{log}: this run was started with {key} {first[key]!r}, not "
                             f"{value!r}: resume it with the same settings, or choose a new "
                             "run directory")
