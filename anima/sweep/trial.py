"""One trial of a sweep: train its run directory, then evaluate it, each step skipped
when already done.

:func:`execute` is what a Ray task runs (on any node; every path in its
:class:`Record` is absolute, on storage every node reaches). It trains in a
subprocess (``python -m anima.sweep.trial``: :func:`anima.train.train` with the
sweep's checkpoint cadence; with ``until_bar``, :func:`anima.time_to_bar.measure`,
which evaluates every N decisions and stops at the first evaluation that meets the
bar), so that a trial is an ordinary run directory —
``anima train SPEC --run-dir RUN --resume`` continues it, the studio plays it —
and a worker that dies takes only that process with it:

- the training process runs in a session of its own and watches its parent: when the
  worker running it dies, it checkpoints after the current iteration and exits
  (SIGTERM's path);
- a retried trial waits for the previous attempt's process to let go of the run's
  ``train.lock``, then resumes from the newest checkpoint (``--resume`` semantics:
  the same step count, schedule and random streams);
- a finished training leaves ``RUN/done`` holding the sweep's steps; an until_bar
  trial is trained once its measurement, in ``RUN/time_to_bar.jsonl``, is finished
  under the trial's settings (its bar met, or trained to where it gives up), so one that
  gave up at 2M goes on in a sweep that gives up later; each evaluation is cached in
  ``RUN/evals/KEY.json``, keyed by its options and valid for the checkpoint it read.

A training process killed by a signal raises :class:`Interrupted` (Ray retries it);
a user mistake or a crash raises :class:`Failed` with the log's last line.
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

DONE = "done"
EVALS = "evals"
LOCK_WAIT_S = 600.0  # how long a retried trial waits for its previous attempt's process
# how soon a training process notices its worker died (a tiny trial trains 1,000+
# decisions a second: a slower poll lets an orphan run on to its last step)
PARENT_POLL_S = 0.1
STOP_WAIT_S = 300.0  # how long a cancelled trial gives its training to checkpoint
WAIT_S = 0.5  # the task's polls of its process


class Interrupted(RuntimeError):
    """The training process was stopped by a signal (a worker or node lost, a kill):
    the trial is retried and resumes from its checkpoint."""


class Failed(RuntimeError):
    """The trial cannot succeed as it is (a refusal, a crash): not retried."""


@dataclasses.dataclass(frozen=True)
class Record:
    """What a worker needs to run one trial; plain values, absolute paths."""

    name: str
    seed: int
    steps: int
    spec_file: str  # the variant's spec (SWEEP_DIR/specs/VARIANT.yaml)
    run_dir: str
    log: str  # the training's and evaluations' output, appended
    state: str  # SWEEP_DIR/state/NAME.json: phase and attempt, for the progress line
    evals: tuple  # ((label, options), ...): file.Eval's label and options()
    checkpoint_steps: int
    checkpoint_seconds: float
    report_steps: int
    backend: str | None = None
    # with until_bar: {"bar": name, "bar_spec": the spec file the bar reads, "every",
    # "episodes", "seconds", "give_up"} (anima.time_to_bar.Trial's, its steps the sweep's)
    until_bar: dict | None = None


# -- what a finished trial has on disk ---------------------------------------

def done_steps(run_dir: Path) -> int:
    """The steps a trial finished, from its ``done`` marker (0: none): a plain trial
    trained to them; an until_bar trial's measurement finished within them."""
    try:
        text = (Path(run_dir) / DONE).read_text().strip()
    except OSError:
        return 0
    return int(text) if text.isdigit() else 0


def eval_key(options: dict) -> str:
    return hashlib.sha256(json.dumps(options, sort_keys=True).encode()).hexdigest()[:16]


def newest_checkpoint(run_dir: Path) -> int | None:
    from anima.ppo import checkpoint

    steps = checkpoint.list_steps(Path(run_dir) / "checkpoints")
    return steps[-1] if steps else None


def cached_eval(run_dir: Path, options: dict) -> dict | None:
    """The cached result of the evaluation with ``options``, if it read the run's
    newest checkpoint."""
    path = Path(run_dir) / EVALS / f"{eval_key(options)}.json"
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if stored.get("options") != options or stored.get("step") != newest_checkpoint(run_dir):
        return None
    return stored["result"]


def trained(rec: Record) -> bool:
    """Whether the trial's training is over: a plain trial's steps trained (its ``done``);
    an until_bar trial's measurement finished under the trial's settings (its bar met,
    or trained to where it gives up: one that gave up earlier goes on)."""
    if rec.until_bar is None:
        return done_steps(Path(rec.run_dir)) >= rec.steps
    from anima import time_to_bar as ttb

    return ttb.finished(ttb.report(ttb.peek_log(Path(rec.run_dir) / ttb.LOG), measurement(rec)))


def finished(rec: Record) -> dict | None:
    """The trial's result (:func:`execute`'s), if it is trained and each evaluation is
    cached; else None."""
    if not trained(rec):
        return None
    results = {}
    for label, options in rec.evals:
        if (res := cached_eval(Path(rec.run_dir), options)) is None:
            return None
        results[label] = res
    return _result(rec, results)


def measurement(rec: Record):
    """The :class:`anima.time_to_bar.Trial` an until_bar trial measures."""
    return _measurement(rec.until_bar, rec.spec_file, rec.seed, rec.steps)


def time_to_bar(rec: Record) -> dict:
    """An until_bar trial's time to its bar, from its log: met?, the decisions and the
    training seconds there (else the decisions trained and their seconds), the bar and
    the figure measured."""
    from anima import time_to_bar as ttb

    out = ttb.report(ttb.peek_log(Path(rec.run_dir) / ttb.LOG), measurement(rec))
    return {k: out[k] for k in ("met", "step", "train_s", "trained_to", "bar", "measured",
                                "evaluations", "eval_s")}


def check_run(rec: Record) -> None:
    """The trial's run directory and the kind of training it is for: an until_bar trial's
    holds nothing yet or a measurement of its settings, a plain trial's no measurement;
    UsageError (one line) otherwise."""
    from anima import time_to_bar as ttb
    from anima.errors import UsageError

    run = Path(rec.run_dir)
    if rec.until_bar is not None:
        ttb.check_log(run, measurement(rec))
    elif (run / ttb.LOG).exists():
        raise UsageError(f"{run} holds a measurement of its time to the bar ({ttb.LOG}): "
                         "add the sweep's until_bar, or use another --runs")


def _measurement(until_bar: dict, spec_file: str, seed: int, steps: int):
    from anima import time_to_bar as ttb

    return ttb.Trial(until_bar["bar"], Path(spec_file), seed, until_bar["every"], steps, {},
                     until_bar["episodes"], until_bar["seconds"], Path(until_bar["bar_spec"]),
                     until_bar["give_up"])


def _result(rec: Record, evals: dict) -> dict:
    """{"name", "evals"} and, for an until_bar trial, its "time_to_bar"."""
    out = {"name": rec.name, "evals": evals}
    if rec.until_bar is not None:
        out["time_to_bar"] = time_to_bar(rec)
    return out


# -- the task ------------------------------------------------------------------

def execute(rec: Record) -> dict:
    """Train (or resume, or skip) and evaluate one trial; returns {"name", "evals"} and,
    with until_bar, "time_to_bar" (:func:`time_to_bar`)."""
    run = Path(rec.run_dir)
    attempt = _attempt(rec)
    if not trained(rec):
        _set_state(rec, "training", attempt)
        _wait_for_lock(run)
        _train(rec)
        from anima.ppo import checkpoint

        checkpoint.write_atomic(run / DONE, f"{rec.steps}\n".encode())
    _set_state(rec, "evaluating", attempt)
    todo = [options for _, options in rec.evals if cached_eval(run, options) is None]
    if todo:
        _run_process(rec, "eval", [rec.run_dir, json.dumps(todo)])
    results = {}
    for label, options in rec.evals:
        if (res := cached_eval(run, options)) is None:
            raise Failed(f"{rec.name}: eval {label!r} left no result: {_last_line(rec.log)}")
        results[label] = res
    _set_state(rec, "done", attempt)
    return _result(rec, results)


def _train(rec: Record) -> None:
    argv = [rec.spec_file, rec.run_dir, "--steps", str(rec.steps), "--seed", str(rec.seed),
            "--checkpoint-steps", str(rec.checkpoint_steps),
            "--checkpoint-seconds", repr(rec.checkpoint_seconds),
            "--report-steps", str(rec.report_steps)]
    if rec.backend:
        argv += ["--backend", rec.backend]
    if rec.until_bar is not None:
        argv += ["--until-bar", json.dumps(rec.until_bar)]
    if (Path(rec.run_dir) / "spec.yaml").is_file():
        argv.append("--resume")
    _run_process(rec, "train", argv)


def _run_process(rec: Record, what: str, argv: list[str]) -> None:
    """``python -m anima.sweep.trial WHAT ARGV...``; Interrupted if a signal stopped it,
    Failed if it failed."""
    rc = _call([sys.executable, "-m", "anima.sweep.trial", what, *argv], rec.log)
    if rc == 0:
        return
    if rc < 0 or rc in (128 + signal.SIGINT, 128 + signal.SIGTERM, 128 + signal.SIGKILL):
        raise Interrupted(f"{rec.name}: {what} stopped by a signal (exit {rc}): it resumes "
                          "from its checkpoint")
    raise Failed(f"{rec.name}: {what} failed (exit {rc}): {_last_line(rec.log)}")


def _call(cmd: list[str], log_path: str) -> int:
    """Run ``cmd`` with its output appended to the log; on KeyboardInterrupt (the sweep
    cancelled) SIGINT it, so that it checkpoints, and wait for it.

    It runs in a session of its own, so that Ray's cleanup of a dead worker's process
    group does not kill it mid-iteration: it sees its parent gone and checkpoints
    (:func:`watch_parent`), losing at most one iteration."""
    with open(log_path, "a") as log:
        log.write(f"+ {' '.join(cmd)}\n")
        log.flush()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            while True:  # in short waits: Ray's cancel is raised between them, not in one
                try:
                    return proc.wait(timeout=WAIT_S)
                except subprocess.TimeoutExpired:
                    pass
        except BaseException:
            proc.send_signal(signal.SIGINT)
            deadline = time.monotonic() + STOP_WAIT_S
            while proc.poll() is None and time.monotonic() < deadline:
                try:
                    proc.wait(timeout=WAIT_S)
                except (subprocess.TimeoutExpired, KeyboardInterrupt):
                    pass  # one SIGINT is enough: a second would stop it before its checkpoint
            if proc.poll() is None:
                proc.kill()
            raise


def _wait_for_lock(run: Path, timeout: float = LOCK_WAIT_S) -> None:
    """Until no process holds ``run``'s train.lock (a previous attempt's training,
    orphaned by a worker that died, checkpoints and lets go), for at most ``timeout``
    s; the training then refuses in one line if it is still held."""
    path = run / "train.lock"
    if not path.exists():
        return
    deadline = time.monotonic() + timeout
    while True:
        try:
            fd = os.open(path, os.O_RDONLY)
        except FileNotFoundError:
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() > deadline:
                return
        finally:
            os.close(fd)  # closing releases a lock we took
        time.sleep(0.5)


def _attempt(rec: Record) -> int:
    try:
        before = json.loads(Path(rec.state).read_text())
    except (OSError, ValueError):
        before = {}
    return int(before.get("attempt", 0)) + 1


def _set_state(rec: Record, phase: str, attempt: int) -> None:
    from anima.ppo import checkpoint

    checkpoint.make_dir(Path(rec.state).parent)
    checkpoint.write_atomic(Path(rec.state), json.dumps(
        {"phase": phase, "attempt": attempt, "host": socket.gethostname(), "pid": os.getpid(),
         "time": time.time()}).encode())


def _last_line(log_path: str) -> str:
    """The log's last line that is not a traceback's frame (an error's one line)."""
    try:
        with open(log_path, "rb") as f:
            f.seek(max(0, os.path.getsize(log_path) - 8192))
            lines = [line.strip() for line in f.read().decode(errors="replace").splitlines()]
    except OSError:
        return "(no log)"
    lines = [line for line in lines if line and not line.startswith("+ ")]
    return lines[-1] if lines else "(nothing logged)"


# -- the training process -------------------------------------------------------

def watch_parent(poll_s: float = PARENT_POLL_S) -> None:
    """SIGTERM this process (a checkpoint, then exit) once its parent is gone: the
    worker that started it died, and a retry will resume the run."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(poll_s)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def evaluate_all(run_dir: Path, todo: list[dict]) -> None:
    """Each evaluation (:class:`anima.sweep.file.Eval`'s options) of the run's newest
    policy, as ``anima eval --json`` would give it, cached in ``RUN/evals/`` one by one."""
    from anima import evaluate
    from anima import policy as policy_lib
    from anima.ppo import checkpoint

    pol = policy_lib.load(run_dir)
    step = newest_checkpoint(run_dir)
    checkpoint.make_dir(run_dir / EVALS)
    for options in todo:
        holds = evaluate.parse_holds(pol.spec, [
            (k, tuple(v) if isinstance(v, list) else v) for k, v in options["set"].items()])
        result = evaluate.evaluate(
            pol, episodes=options["episodes"], seconds=options["seconds"], holds=holds,
            sweep=options["sweep"], seed=options["seed"], push=options["push"],
            push_duration=options["push_duration"] or evaluate.PUSH_DURATION_S,
            without_locks=options["without_locks"])
        result = json.loads(json.dumps(result))  # as ``anima eval --json`` prints it
        checkpoint.write_atomic(run_dir / EVALS / f"{eval_key(options)}.json", (json.dumps(
            {"options": options, "step": step, "result": result}, indent=2) + "\n").encode())
        print(f"eval {json.dumps(options)}: step {result['step']:,}, fall rate "
              f"{result['fall_rate']:.2f}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """``python -m anima.sweep.trial train SPEC RUN_DIR --steps N --seed S [...]``: train
    one trial (:func:`anima.train.train`, checkpointing every ``--checkpoint-steps``;
    with ``--until-bar JSON``, :func:`anima.time_to_bar.measure`, which resumes a run
    by itself); ``python -m anima.sweep.trial eval RUN_DIR OPTIONS_JSON``: evaluate it."""
    p = argparse.ArgumentParser(prog="python -m anima.sweep.trial")
    sub = p.add_subparsers(dest="what", required=True)
    t = sub.add_parser("train")
    t.add_argument("spec")
    t.add_argument("run_dir")
    t.add_argument("--steps", type=int, required=True)
    t.add_argument("--seed", type=int, required=True)
    t.add_argument("--checkpoint-steps", type=int, required=True)
    t.add_argument("--checkpoint-seconds", type=float, required=True)
    t.add_argument("--report-steps", type=int, required=True)
    t.add_argument("--backend", choices=("cpu", "mjx"), default=None)
    t.add_argument("--resume", action="store_true")
    t.add_argument("--until-bar", default=None, metavar="JSON",
                   help="measure the time to the bar (Record.until_bar) instead")
    e = sub.add_parser("eval")
    e.add_argument("run_dir")
    e.add_argument("options", help="a JSON list of evaluations' options")
    args = p.parse_args(argv)
    from anima import spec as spec_lib
    from anima.errors import UsageError

    # a Ray worker blocks SIGINT, and a blocked signal stays blocked across exec: unblock
    # it, so that SIGINT (the sweep stopped) reaches the training's checkpointing handler
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    watch_parent()
    try:
        if args.what == "eval":
            evaluate_all(Path(args.run_dir), json.loads(args.options))
            return 0
        if args.until_bar is not None:
            return _measure(args)
        from anima.train import train

        spec = spec_lib.load(Path(args.spec))
        out = train(spec, args.run_dir, steps=args.steps, seed=args.seed, resume=args.resume,
                    checkpoint_steps=args.checkpoint_steps,
                    checkpoint_seconds=args.checkpoint_seconds,
                    report_steps=args.report_steps, backend=args.backend)
    except spec_lib.SpecError as err:
        print(f"error: {args.spec}: {err}", file=sys.stderr)
        return 2
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 128 + int(out["signal"]) if out["signal"] is not None else 0


def _measure(args) -> int:
    """The training process of an until_bar trial: 0 once measured, 128 + SIGINT if
    stopped (at a checkpoint: a retry resumes it)."""
    from anima import time_to_bar as ttb

    trial = _measurement(json.loads(args.until_bar), args.spec, args.seed, args.steps)
    try:
        out = ttb.measure(trial, Path(args.run_dir), report_steps=args.report_steps,
                          checkpoint_steps=args.checkpoint_steps,
                          checkpoint_seconds=args.checkpoint_seconds, backend=args.backend)
    except KeyboardInterrupt:
        return 128 + signal.SIGINT
    print(ttb.report_line(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
