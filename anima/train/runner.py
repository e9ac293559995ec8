"""``anima train``: PPO over a collector, into a run directory.

The runner's loop, as RSL-RL's: collect (act → step → record, on the host or in
one scan on the device) → learn (GAE + the PPO update, jitted) → log →
checkpoint. :func:`train` is the one impure loop, for every backend: a
collector (:class:`anima.train.host.HostCollector` on the CPU backend,
:class:`anima.train.device.DeviceCollector` on MJX) owns the simulations; the
runner owns the learner, the run directory (:mod:`anima.train.rundir`), the
signals and the sinks.

A run directory has one writer (``train.lock``), and a kill at any moment
loses at most the decisions since the last checkpoint: one every
``checkpoint_steps`` decisions or ``checkpoint_seconds`` of wall clock,
whichever comes first (:mod:`anima.train.rundir` says how a resume recovers).
A full disk stops the run with one line; the checkpoint before it is intact.

Resume is exact: a checkpoint holds the parameters, the optimizer, the
normalizer, the learner's PRNG key, the collector's full state (physics,
targets, random streams, observations in hand, running episodes) and the
report sums, so that an interrupted run resumed reaches the same parameters as
an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import errno
import signal
import sys
import time
from pathlib import Path
from typing import Callable

import jax
import numpy as np

from anima import mirror
from anima import policy as policy_lib
from anima import spec as spec_lib
from anima.env import hold_pose_action
from anima.errors import UsageError
from anima.ppo import checkpoint, schedule
from anima.ppo.learner import Learner
from anima.train import fade as fade_lib
from anima.train import rundir
from anima.train.logger import Logger
from anima.train.signals import StopFlag
from anima.train.tally import Tally, report_row

REPORT_STEPS = 20_000       # decisions between reports (rounded to whole iterations)
CHECKPOINT_STEPS = 500_000  # decisions between checkpoints (and one at the end)
CHECKPOINT_SECONDS = 300.0  # ... or wall-clock seconds, whichever comes first
KEEP = 3                    # checkpoints kept


def make_collector(backend: str, spec, nsim: int, seed: int):
    """The collector of ``backend`` ("cpu" or "mjx") for ``nsim`` characters."""
    if backend == "mjx":
        from anima.train.device import DeviceCollector

        return DeviceCollector(spec, nsim, seed)
    from anima.train.host import HostCollector

    return HostCollector(spec, nsim, seed)


def train(spec, run_dir, *, steps: int | None = None, envs: int | None = None,
          seed: int | None = None, resume: bool = False, stop_at: int | None = None,
          report_steps: int = REPORT_STEPS, checkpoint_steps: int = CHECKPOINT_STEPS,
          checkpoint_seconds: float = CHECKPOINT_SECONDS, keep: int = KEEP,
          progress: Callable[[str], None] | None = None, backend: str | None = None) -> dict:
    """Train ``spec`` into ``run_dir``; returns {"step", "stopped", "signal", "config", "state"}.

    steps, envs, seed override the spec's ``training:`` (which overrides its preset).
    ``stop_at`` stops (with a checkpoint) once that many decisions are done, as an
    interruption would: the test of exact resume uses it. ``backend`` ("cpu" or
    "mjx") overrides the spec's ``physics.backend``. Notes (what a resume recovered
    from) go to stderr, one line each.
    """
    progress = progress or (lambda line: print(line, flush=True))
    backend = backend or spec.physics.backend
    run_dir = Path(run_dir)
    with rundir.held(run_dir, resume), disk_full_stops(run_dir):
        start = rundir.start(run_dir, spec, backend, resume, steps=steps, envs=envs, seed=seed,
                             note=note)
        run = Run(spec, run_dir, start, backend, keep, progress, resumed=resume)
        try:
            return run.loop(stop_at, report_steps, checkpoint_steps, checkpoint_seconds)
        finally:
            run.close()


def note(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@contextlib.contextmanager
def disk_full_stops(run_dir: Path):
    """A full disk (or quota) is a UsageError of one line: the run stops, its newest
    checkpoint intact (a checkpoint write that failed removed its temporary file)."""
    try:
        yield
    except OSError as err:
        if err.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        steps = checkpoint.list_steps(run_dir / "checkpoints")
        kept = (f"its checkpoint of step {steps[-1]:,} is intact" if steps
                else "nothing was checkpointed")
        raise UsageError(f"{err.filename or run_dir}: {err.strerror}: {kept}; free space, then "
                         "continue with --resume") from None


class Run:
    """One training's learner, collector and sinks, from a :class:`rundir.Start`."""

    def __init__(self, spec, run_dir: Path, start: rundir.Start, backend: str, keep: int,
                 progress: Callable[[str], None], resumed: bool):
        cfg = self.cfg = start.cfg
        self.spec, self.run_dir, self.keep, self.progress = spec, run_dir, keep, progress
        if backend == "mjx":
            devices = jax.local_devices()
            progress(f"compiling the MJX rollout ({cfg.envs} characters x {cfg.unroll} steps) "
                     f"on {len(devices)} {devices[0].platform} device(s)")
        self.collector = make_collector(backend, spec, cfg.envs, cfg.seed)
        t = self.collector.tables
        self.learner = Learner(cfg, t.obs_dim, t.action_dim, mirror=mirror.for_learner(spec))
        self.tally = Tally(len(t.term_names), len(t.item_labels))
        self.state = self.learner.init(cfg.seed, mean_action=(
            hold_pose_action(t.static) if cfg.init_mean == "pose" else None))
        self.step, self.lr_scale = start.step, 1.0
        self.fade = (fade_lib.Fade(spec.lock_fade, self.total - cfg.buffer_size, t.term_names)
                     if spec.lock_fade is not None else None)
        if self.fade is not None and (line := self.fade.note()):
            progress(line)
        if start.tree is not None:
            self._restore(start.tree)
        else:
            rundir.write_snapshot(run_dir, spec)
        self.collector.prepare(self.learner, cfg.unroll)
        self.logger = Logger(run_dir, start.step, resumed, progress, note)
        self.stop = StopFlag()
        self.saved_at = time.monotonic()  # the wall clock of the last checkpoint

    def _restore(self, tree: dict) -> None:
        cfg = self.cfg
        self.state = self.learner.restore(self.state, tree)
        self.collector.set_state(tree["env"])
        self.tally.load(tree["stats"])
        if self.fade is not None:
            self.fade.load(tree.get("lock_fade"))
        run = tree["run"]
        self.lr_scale = schedule.resumed_lr_scale(cfg, float(run.get("lr_scale", 1.0)),
                                                  self.step, int(run["steps"]))
        self.progress(f"resuming {self.run_dir} at step {self.step:,} of {cfg.steps:,}"
                      if self.step < self.total else
                      f"{self.run_dir} is already trained to step {self.step:,} "
                      "(--steps to go further)")

    @property
    def total(self) -> int:
        """Decisions at the end of the last iteration."""
        return self.cfg.iterations * self.cfg.buffer_size

    def loop(self, stop_at: int | None, report_steps: int, checkpoint_steps: int,
             checkpoint_seconds: float) -> dict:
        cfg = self.cfg
        report_every = max(1, round(report_steps / cfg.buffer_size))
        ckpt_every = max(1, round(checkpoint_steps / cfg.buffer_size))
        wall0 = time.perf_counter()
        with self.stop.installed():
            for it in range(self.step // cfg.buffer_size, cfg.iterations):
                if self.stop.signum is not None or (stop_at is not None and self.step >= stop_at):
                    break
                lr = self.iterate()
                last = it + 1 == cfg.iterations
                if (it + 1) % report_every == 0 or last:
                    self.report(lr, time.perf_counter() - wall0)
                if ((it + 1) % ckpt_every == 0 or last
                        or time.monotonic() - self.saved_at >= checkpoint_seconds):
                    self.save()
            stopped = self.finish()
        return {"step": self.step, "stopped": stopped, "signal": self.stop.signum,
                "config": cfg, "state": self.state}

    def iterate(self) -> float:
        """One iteration: collect, then learn (GAE, epochs × minibatches, normalizer,
        one jitted call). Returns its step size."""
        lr = schedule.learning_rate(self.cfg, self.lr_scale, self.step)
        t0 = time.perf_counter()
        if self.fade is not None:  # this iteration's lock strength, from the step count
            self.collector.set_lock_strength(self.fade.strength(self.step))
        data, sums = self.collector.collect(self.state)
        if self.fade is not None and self.fade.observe(self.step + self.cfg.buffer_size,
                                                       jax.device_get(sums)):
            self.progress(f"lock_fade: {self.fade.when.term} satisfied in at least "
                          f"{self.fade.when.satisfied:.0%} of an iteration's decisions at step "
                          f"{self.step + self.cfg.buffer_size:,}: the locks fade out over the "
                          f"next {self.fade.over:,} decisions")
        t1 = time.perf_counter()
        self.state, metrics = self.learner.update(self.state, data, np.float32(lr))
        metrics = jax.device_get(metrics)
        self.lr_scale = schedule.adapt_lr_scale(self.cfg, self.lr_scale, float(metrics["kl"]))
        self.tally.add(sums, t1 - t0, metrics, time.perf_counter() - t1)
        self.step += self.cfg.buffer_size
        return lr

    def report(self, lr: float, wall: float) -> None:
        t = self.collector.tables
        row = report_row(self.tally, (t.term_names, t.item_labels), self.step, lr, wall,
                         self.collector.diverged_resets, self.collector.backend)
        if self.fade is not None:  # the strength of the iteration just reported
            row[fade_lib.STRENGTH_KEY] = self.fade.strength(self.step - self.cfg.buffer_size)
            row[fade_lib.BEGAN_KEY] = self.fade.window()[0] if (
                self.fade.when is None or self.fade.began is not None) else None
        self.logger.write(row, self.cfg.steps)
        self.tally.clear()

    def save(self) -> None:
        """A checkpoint of now, after the reports it counts are on the disk."""
        self.logger.sync()
        s = self.state
        pol = policy_lib.Policy(self.spec, s.params, s.normalizer, self.cfg.hidden, self.step)
        extra = {"opt_state": s.opt_state, "key": np.asarray(s.key),
                 "obs": np.asarray(self.collector.obs), "env": self.collector.get_state(),
                 "stats": self.tally.state(),
                 **({"lock_fade": self.fade.state()} if self.fade is not None else {}),
                 "run": rundir.run_record(self.cfg, self.lr_scale, self.collector.backend)}
        policy_lib.save(self.run_dir, pol, extra, keep=self.keep)
        self.saved_at = time.monotonic()

    def finish(self) -> bool:
        """After the iterations: checkpoint and say so if the run stopped early; True then."""
        stopped = self.step < self.total
        if stopped:
            self.save()
            why = signal.Signals(self.stop.signum).name if self.stop.signum else "stop_at"
            self.progress(f"stopped ({why}) at step {self.step:,}; checkpoint written, "
                          "continue with --resume")
        return stopped

    def close(self) -> None:
        self.logger.close()
        self.collector.close()


def cli(args) -> int:
    """``anima train SPEC --run-dir DIR [--steps N] [--envs N] [--seed S] [--resume]``."""
    try:
        spec = spec_lib.load(Path(args.spec))
    except spec_lib.SpecError as err:
        raise UsageError(f"{args.spec}: {err}") from None
    out = train(spec, args.run_dir, steps=args.steps, envs=args.envs, seed=args.seed,
                resume=args.resume, backend=args.backend)
    if out["signal"] is not None:
        return 128 + int(out["signal"])
    return 0
