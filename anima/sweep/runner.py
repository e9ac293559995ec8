"""``anima sweep``: the driver. It lays out the sweep's folder, submits one Ray task
per unfinished trial, shows the progress, and writes the table.

Ray core tasks, not Ray Tune: a trial is a subprocess that trains an ordinary run
directory and checkpoints itself (:mod:`anima.sweep.trial`), so all a sweep needs
from Ray is placement (one trial per CPU, on any node) and retries when a worker or
a node dies (``max_retries``; a training killed by a signal raises
:class:`~anima.sweep.trial.Interrupted`, retried too). Tune would add its own trial
directories, result syncing and trainable API around that, and its dependencies.

The sweep's folder (``--storage``, default ``runs/sweeps/NAME``; on a cluster, a
path every node reaches)::

    specs/VARIANT.yaml     each variant's spec, as its trials train it
    specs/bars/BASE.yaml   with until_bar, each base spec, as its trials' bar reads it
    trials/NAME/           each trial's run directory (``--runs DIR`` puts them elsewhere)
    logs/NAME.log          each trial's training and evaluation output, appended
    state/NAME.json        each trial's phase and attempt (the progress reads it)
    table.md, table.json   the results, written at the end
"""

from __future__ import annotations

import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

from anima import time_to_bar as ttb
from anima.errors import UsageError
from anima.interrupts import let_sigint_through, stopped_by_signals
from anima.sweep import file as sweep_file
from anima.sweep import table as table_lib
from anima.sweep import trial as trial_lib

DEFAULT_STORAGE = Path("runs") / "sweeps"
SPECS = "specs"
PROGRESS_S = 10.0
OBJECT_STORE_BYTES = 200 * 1024 * 1024  # a local runtime's: the tasks pass small records
LOCAL_ONLY = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # "0": Ray's nodes take the loopback address


# -- the sweep's folder ----------------------------------------------------------

def prepare(plan: sweep_file.Plan, storage: Path, runs: Path | None = None
            ) -> list[trial_lib.Record]:
    """Write each variant's spec into ``storage/specs`` (with until_bar, each base spec
    into ``storage/specs/bars``: the bars read them) and return the trials' records;
    UsageError (one line) if a trial's existing run directory belongs to another spec
    or another kind of trial, or was trained past the sweep's steps."""
    from anima.ppo import checkpoint

    storage = storage.resolve()
    runs = (runs or storage / "trials").resolve()
    for folder in (storage, storage / SPECS, runs, storage / "logs", storage / "state"):
        checkpoint.make_dir(folder)
    for v in plan.variants:
        _write_spec(_spec_file(storage, v.name), v.spec)
        if plan.sweep.until_bar is not None:
            _write_spec(_bar_spec_file(storage, v.base), v.base_spec)
    recs = records(plan, storage, runs)
    check_runs(plan, recs)
    return recs


def records(plan: sweep_file.Plan, storage: Path, runs: Path) -> list[trial_lib.Record]:
    """The trials' records, their paths under ``storage`` and ``runs`` (nothing written)."""
    s = plan.sweep
    evals = tuple((ev.label, ev.options()) for ev in s.evals)
    return [trial_lib.Record(
        name=t.name, seed=t.seed, steps=s.steps, spec_file=str(_spec_file(storage, t.variant.name)),
        run_dir=str(runs / t.name), log=str(storage / "logs" / f"{t.name}.log"),
        state=str(storage / "state" / f"{t.name}.json"), evals=evals,
        checkpoint_steps=s.checkpoint_steps, checkpoint_seconds=s.checkpoint_seconds,
        report_steps=s.report_steps, backend=s.backend,
        until_bar=_until_bar(s, t.variant, storage)) for t in plan.trials]


def check_runs(plan: sweep_file.Plan, recs: list[trial_lib.Record]) -> None:
    """The trials' run directories that exist already (an earlier sweep's, or runs trained
    elsewhere into the same names) are theirs: trained on the trial's spec, the same kind
    of trial (:func:`anima.sweep.trial.check_run`), not past the sweep's steps;
    UsageError (one line) otherwise."""
    from anima.train import rundir

    for t, rec in zip(plan.trials, recs, strict=True):
        run = Path(rec.run_dir)
        try:
            if (run / "spec.yaml").is_file():
                rundir.check_resume(run, t.variant.spec)
            trial_lib.check_run(rec)
        except UsageError as err:
            raise UsageError(f"trial {t.name}: {err}") from None
        if (done := trial_lib.done_steps(run)) > plan.sweep.steps:
            raise UsageError(f"trial {t.name}: {run} was trained to {done:,} steps, more than "
                             f"the sweep's steps ({plan.sweep.steps:,}): raise steps, or use "
                             "another --runs")


def _spec_file(storage: Path, variant: str) -> Path:
    return storage / SPECS / f"{variant}.yaml"


def _bar_spec_file(storage: Path, base: str) -> Path:
    return storage / SPECS / "bars" / f"{base}.yaml"


def _write_spec(path: Path, spec) -> None:
    """``spec`` into ``path`` (its files' paths relative to it), unless it holds it already."""
    from anima import spec as spec_lib
    from anima.ppo import checkpoint

    checkpoint.make_dir(path.parent)
    text = spec_lib.dump(spec_lib.relocated(spec, path.parent)).encode()
    if not path.is_file() or path.read_bytes() != text:
        checkpoint.write_atomic(path, text)


def _until_bar(sweep: sweep_file.Sweep, variant: sweep_file.Variant, storage: Path
               ) -> dict | None:
    """A trial's :attr:`~anima.sweep.trial.Record.until_bar` (None without until_bar)."""
    u = sweep.until_bar
    if u is None:
        return None
    return {"bar": u.bar_of(variant.base), "bar_spec": str(_bar_spec_file(storage, variant.base)),
            "every": u.every, "episodes": u.episodes, "seconds": u.seconds,
            "give_up": u.give_up}


# -- running it --------------------------------------------------------------------

def _task(rec: trial_lib.Record) -> dict:
    """What a Ray worker runs for one trial."""
    return trial_lib.execute(rec)


def run(records: list[trial_lib.Record], *, address: str | None = None,
        trials_at_once: int | None = None, cpus_per_trial: float = 1.0, retries: int = 3,
        progress_s: float = PROGRESS_S, say: Callable[[str], None] | None = None
        ) -> tuple[dict, dict]:
    """Run the unfinished trials on Ray (a local runtime without ``address``); returns
    ({trial name: result}, {trial name: the one-line reason it failed})."""
    say = say or (lambda line: print(line, flush=True))
    results, todo = _finished(records, say)
    failed: dict = {}
    if not todo:
        return results, failed
    let_sigint_through()
    ray, started_here, trials_at_once = _ray_runtime(address, trials_at_once, cpus_per_trial,
                                                     say)
    remote = ray.remote(_task).options(
        num_cpus=cpus_per_trial, max_retries=retries,
        retry_exceptions=[trial_lib.Interrupted])
    try:
        with stopped_by_signals():  # after ray.init, which installs a SIGTERM handler of its own
            _drive(ray, remote, todo, trials_at_once, results, failed, progress_s, say)
    finally:
        if started_here:
            ray.shutdown()
    return results, failed


def _finished(records: list[trial_lib.Record], say) -> tuple[dict, list]:
    """({name: result} of the trials trained and evaluated already, the others)."""
    results, todo = {}, []
    for rec in records:
        if (res := trial_lib.finished(rec)) is not None:
            results[rec.name] = res
        else:
            todo.append(rec)
    if results:
        say(f"{len(results)} of {len(records)} trials already finished (trained and evaluated)")
    return results, todo


def _ray_runtime(address: str | None, trials_at_once: int | None, cpus_per_trial: float, say):
    """(the ray module, whether this call started its runtime, trials at once): a local
    runtime without ``address``, else the cluster there; one already started is used."""
    if address is None and "ray" not in sys.modules:
        # a local runtime on the loopback address only: nothing of it is reachable from
        # the network (Ray's switch for a single-machine runtime, as on macOS)
        os.environ.setdefault(LOCAL_ONLY, "0")
    try:
        import ray
    except ImportError:
        raise UsageError("anima sweep needs Ray: pip install 'anima[sweep]' "
                         "(docs/sweeps.md)") from None
    started_here = not ray.is_initialized()
    # Ray forks and execs its processes; the driver has imported JAX (the spec checks),
    # whose warning about fork in a threaded process does not apply to an exec
    warnings.filterwarnings("ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning)
    if started_here:
        if address is None:
            trials_at_once = trials_at_once or os.cpu_count() or 1
            ray.init(num_cpus=int(max(1, trials_at_once * cpus_per_trial)),
                     include_dashboard=False, log_to_driver=False,
                     object_store_memory=OBJECT_STORE_BYTES)
            say(f"started a local Ray runtime: {trials_at_once} trial(s) at once")
        else:
            ray.init(address=address, log_to_driver=False)
            cpus = ray.cluster_resources().get("CPU", 0)
            say(f"joined the Ray cluster at {address}: {len(ray.nodes())} node(s), {cpus:g} CPUs")
    return ray, started_here, trials_at_once


def _drive(ray, remote, todo: list, trials_at_once: int | None, results: dict, failed: dict,
           progress_s: float, say) -> None:
    """Submit the trials (at most ``trials_at_once`` in flight), collect each as it ends
    into ``results`` or ``failed``, report progress; Ctrl-C stops the running ones at
    their next checkpoint."""
    watch = Progress(todo, say)
    pending = list(todo)
    flight: dict = {}  # ObjectRef -> Record
    try:
        while pending or flight:
            while pending and (trials_at_once is None or len(flight) < trials_at_once):
                rec = pending.pop(0)
                flight[remote.remote(rec)] = rec
            ready, _ = ray.wait(list(flight), num_returns=1, timeout=1.0)
            for ref in ready:
                rec = flight.pop(ref)
                try:
                    results[rec.name] = ray.get(ref)
                    watch.finished(rec, results[rec.name])
                except ray.exceptions.RayError as err:
                    failed[rec.name] = _reason(err)
                    watch.failed(rec, failed[rec.name])
            watch.tick(progress_s)
    except KeyboardInterrupt:
        say(f"interrupted: stopping {len(flight)} running trial(s) at their next checkpoint "
            "(run the same command again to continue them)")
        for ref in flight:
            ray.cancel(ref)  # the task SIGINTs its training, which checkpoints and exits
        if flight:  # a cancelled task's result is ready once the task has ended
            ray.wait(list(flight), num_returns=len(flight), timeout=trial_lib.STOP_WAIT_S)
        raise


def _reason(err: Exception) -> str:
    """One line for a trial's failure: its own message, or Ray's first line."""
    cause = getattr(err, "cause", None)
    if isinstance(cause, (trial_lib.Failed, trial_lib.Interrupted)):
        return str(cause)
    lines = [line for line in str(err).splitlines() if line.strip()]
    return lines[0].strip() if lines else type(err).__name__


class Progress:
    """The console's view of a sweep: trials done, running and failed, each running
    trial's steps and latest reward (its metrics.jsonl) and, with until_bar, its latest
    evaluation's verdict (its time_to_bar.jsonl), and the time left."""

    def __init__(self, records: list[trial_lib.Record], say: Callable[[str], None]):
        self.records, self.say = records, say
        self.t0 = time.monotonic()
        self.wall0 = time.time()
        self.shown = 0.0
        self.first = {r.name: _last_row(r.run_dir).get("step", 0) for r in records}
        self.done: set[str] = set()
        self.bad: set[str] = set()
        self.attempts: dict[str, int] = {}

    def finished(self, rec: trial_lib.Record, result: dict) -> None:
        self.done.add(rec.name)
        bar = result.get("time_to_bar")
        self.say(f"{rec.name}: done" + (f" ({table_lib.bar_verdict(bar)})" if bar else ""))

    def failed(self, rec: trial_lib.Record, reason: str) -> None:
        self.bad.add(rec.name)
        self.say(f"{rec.name}: failed: {reason}")

    def tick(self, every: float) -> None:
        now = time.monotonic()
        states = {r.name: self._state(r) for r in self.records}
        for r in self.records:
            attempt = states[r.name].get("attempt", 0)
            if attempt > 1 and attempt > self.attempts.get(r.name, 1):
                self.say(f"{r.name}: attempt {attempt} on {states[r.name].get('host')} "
                         "(the previous one stopped; resuming from its checkpoint)")
            self.attempts[r.name] = max(attempt, self.attempts.get(r.name, 1))
        if now - self.shown < every:
            return
        self.shown = now
        running = [r for r in self.records if r.name not in self.done | self.bad
                   and states[r.name].get("phase") in ("training", "evaluating")]
        waiting = len(self.records) - len(self.done) - len(self.bad) - len(running)
        lines = [f"[{_duration(now - self.t0)}] {len(self.done)}/{len(self.records)} done, "
                 f"{len(running)} running, {len(self.bad)} failed, {waiting} waiting; "
                 f"ETA {self._eta(now)}"]
        for r in running:
            row = _last_row(r.run_dir)
            phase = states[r.name]["phase"]
            what = (f"step {row.get('step', 0):,}/{_horizon(r):,}" if phase == "training"
                    else "evaluating")
            reward = row.get("Environment/Cumulative Reward")
            extra = f", reward {reward:.2f}" if isinstance(reward, (int, float)) else ""
            if r.until_bar is not None and (last := ttb.latest(r.run_dir)) is not None:
                extra += f", {ttb.verdict(last)}"
            tries = f", attempt {states[r.name]['attempt']}" if states[r.name]["attempt"] > 1 else ""
            lines.append(f"  {r.name}: {what}{extra}{tries}")
        self.say("\n".join(lines))

    def _state(self, rec: trial_lib.Record) -> dict:
        """The trial's state file, if written in this session."""
        try:
            state = json.loads(Path(rec.state).read_text())
        except (OSError, ValueError):
            return {}
        return state if state.get("time", 0) >= self.wall0 - 1 else {}

    def _eta(self, now: float) -> str:
        """From the decisions trained in this session so far, to every trial's horizon
        (an until_bar trial that meets its bar sooner ends sooner)."""
        gained, left = 0, 0
        for r in self.records:
            if r.name in self.bad:
                continue
            step = _last_row(r.run_dir).get("step", 0)
            gained += max(0, step - self.first[r.name])
            if r.name not in self.done:
                left += max(0, _horizon(r) - step)
        if not gained:
            return "–"
        return _duration(left * (now - self.t0) / gained)


def _horizon(rec: trial_lib.Record) -> int:
    """The decisions a trial trains at most: its steps, or an until_bar trial's give-up."""
    give_up = (rec.until_bar or {}).get("give_up")
    return rec.steps if give_up is None else min(rec.steps, give_up)


def _last_row(run_dir: str) -> dict:
    """The last complete report of a run's metrics.jsonl ({} without one)."""
    path = Path(run_dir) / "metrics.jsonl"
    try:
        with open(path, "rb") as f:
            f.seek(max(0, path.stat().st_size - 65536))
            lines = f.read().decode(errors="replace").splitlines()
    except OSError:
        return {}
    for line in reversed(lines):
        try:
            return json.loads(line)
        except ValueError:
            continue
    return {}


def _duration(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else \
        f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


# -- the table ----------------------------------------------------------------------

def table(plan: sweep_file.Plan, results: dict, failed: dict) -> dict:
    """table.json: per variant, per evaluation, each headline number's mean and spread
    over the seeds and every seed's value (None for a trial that did not finish); with
    until_bar, per variant its time to the bar (:func:`table.summarize_time_to_bar`)."""
    s = plan.sweep
    out = {"sweep": plan.name, "steps": s.steps, "seeds": len(s.seeds),
           "seed_ids": list(s.seeds),
           "evals": {ev.label: ev.options() for ev in s.evals}, "variants": {}}
    if s.until_bar is not None:
        out["until_bar"] = s.until_bar.model_dump()
    for v in plan.variants:
        trials = [t for t in plan.trials if t.variant is v]
        entry = {"spec": v.base, "set": v.values, "trials": [t.name for t in trials],
                 "missing": [t.name for t in trials if t.name not in results], "evals": {}}
        for ev in s.evals:
            rows = [table_lib.headline(results[t.name]["evals"][ev.label])
                    if t.name in results else None for t in trials]
            entry["evals"][ev.label] = table_lib.summarize_rows(rows)
        if s.until_bar is not None:
            entry["time_to_bar"] = table_lib.summarize_time_to_bar(
                [results[t.name]["time_to_bar"] if t.name in results else None for t in trials])
        out["variants"][v.name] = entry
    out["failed"] = sorted(failed)
    return out


def write_table(storage: Path, tab: dict) -> str:
    from anima.ppo import checkpoint

    text = table_lib.sweep_markdown(tab)
    checkpoint.write_atomic(storage / "table.json", (json.dumps(tab, indent=2) + "\n").encode())
    checkpoint.write_atomic(storage / "table.md", text.encode())
    return text


# -- the command ----------------------------------------------------------------------

def cli(args) -> int:
    """``anima sweep SWEEP.yaml [--address A] [--storage DIR] [--runs DIR] [...]``."""
    plan = sweep_file.load(args.sweep_file)
    storage = Path(args.storage) if args.storage else DEFAULT_STORAGE / plan.name
    runs = Path(args.runs) if args.runs else None
    if args.dry_run:
        return _dry_run(plan, storage, runs)
    records = prepare(plan, storage, runs)
    print(f"sweep {plan.name}: {len(plan.variants)} variant(s) x {len(plan.sweep.seeds)} "
          f"seed(s) = {len(records)} trials of {plan.sweep.steps:,} steps, "
          f"{len(plan.sweep.evals)} eval(s) each; in {storage}", flush=True)
    results, failed = run(records, address=args.address, trials_at_once=args.trials_at_once,
                          cpus_per_trial=args.cpus_per_trial, retries=args.retries)
    text = write_table(storage.resolve(), table(plan, results, failed))
    print(text, end="")
    print(f"wrote {storage / 'table.md'} and {storage / 'table.json'}")
    if failed:
        print(f"{len(failed)} trial(s) failed: " + "; ".join(
            f"{k}: {v}" for k, v in failed.items()), file=sys.stderr)
        return 1
    return 0


def _dry_run(plan: sweep_file.Plan, storage: Path, runs: Path | None) -> int:
    runs = runs or storage / "trials"
    recs = records(plan, storage.resolve(), runs.resolve())
    check_runs(plan, recs)
    print(f"{plan.path}: ok: {len(plan.trials)} trials of {plan.sweep.steps:,} steps "
          f"into {runs}")
    for t, rec in zip(plan.trials, recs, strict=True):
        values = ", ".join(f"{k}={v}" for k, v in t.variant.values.items())
        print(f"  {t.name}: {t.variant.base}" + (f" ({values})" if values else "")
              + f", seed {t.seed}: {_trial_state(rec)}")
    print("  evals: " + "; ".join(ev.label for ev in plan.sweep.evals))
    if (u := plan.sweep.until_bar) is not None:
        bars = sorted({rec.until_bar["bar"] for rec in recs})
        give_up = "" if u.give_up is None else f"; given up at {u.give_up:,} if unmet"
        print(f"  until the bar of {', '.join(bars)}: an evaluation every {u.every:,} "
              f"decisions ({u.episodes} x {u.seconds:g} s){give_up}")
    return 0


def _trial_state(rec: trial_lib.Record) -> str:
    """new, started, trained, or (until_bar) where its measurement stands."""
    run = Path(rec.run_dir)
    if rec.until_bar is not None and (run / "spec.yaml").is_file():
        return table_lib.bar_verdict(trial_lib.time_to_bar(rec))
    return ("trained" if trial_lib.done_steps(run) >= rec.steps
            else "started" if (run / "spec.yaml").is_file() else "new")
