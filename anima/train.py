"""``anima train``: the PPO training loop over a run directory.

The runner's loop, as RSL-RL's: act → step → record → (GAE + update, jitted)
→ log → checkpoint. :func:`train` is the one impure host loop: it steps the
CPU environment, calls the learner's jitted functions, owns the run directory,
the signals and the sinks. A run directory holds ``spec.yaml`` (the snapshot),
``checkpoints/`` (the last few, atomic, checksummed), TensorBoard event files
and ``metrics.jsonl`` (one JSON object per report).

Resume is exact: a checkpoint holds the parameters, the optimizer, the
normalizer, the learner's PRNG key, the environment's full state (physics,
targets, its random streams), the observations in hand and the report
accumulators, so that an interrupted run resumed reaches the same parameters as
an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import jax
import numpy as np
import yaml

from anima import policy as policy_lib
from anima import rollout
from anima import spec as spec_lib
from anima.env import Env
from anima.errors import UsageError
from anima.ppo import checkpoint, networks
from anima.ppo.learner import Config, Learner, Rollout, TrainingState, resolve

REPORT_STEPS = 20_000       # decisions between reports (rounded to whole iterations)
CHECKPOINT_STEPS = 500_000  # decisions between checkpoints (and one at the end)
KEEP = 3                    # checkpoints kept
COLLECT_KEY = 0x5EED        # fold-in constant separating the acting key from the update's


# -- the report accumulators -----------------------------------------------------

class Stats:
    """What happened between two reports: episodes, reward terms, tracking errors (numpy)."""

    def __init__(self, nsim: int, n_terms: int, n_items: int):
        self.ep_return = np.zeros(nsim)   # running, per character
        self.ep_length = np.zeros(nsim)
        self.clear(n_terms, n_items)

    def clear(self, n_terms: int | None = None, n_items: int | None = None):
        n_terms = self.term_sum.size if n_terms is None else n_terms
        n_items = self.err_sum.size if n_items is None else n_items
        self.returns_sum = np.zeros(()); self.lengths_sum = np.zeros(()); self.episodes = np.zeros(())
        self.samples = np.zeros(())
        self.term_sum, self.sat_sum = np.zeros(n_terms), np.zeros(n_terms)
        self.err_sum = np.zeros(n_items)
        self.collect_s = np.zeros(()); self.learn_s = np.zeros(())
        self.metrics_sum: dict[str, np.ndarray] = {}
        self.updates = np.zeros(())

    def record(self, reward, terminated, truncated, info):
        self.ep_return += reward
        self.ep_length += 1
        done = terminated | truncated
        ended = done & ~info["diverged"]
        if ended.any():
            self.returns_sum += self.ep_return[ended].sum()
            self.lengths_sum += self.ep_length[ended].sum()
            self.episodes += ended.sum()
        self.ep_return[done] = 0.0
        self.ep_length[done] = 0.0
        self.samples += reward.size
        self.term_sum += info["terms"].sum(0)
        self.sat_sum += (info["r_norm"] >= 1.0 - 1e-6).sum(0)
        self.err_sum += info["errors"].sum(0)

    def record_update(self, metrics: dict):
        for k, v in metrics.items():
            self.metrics_sum[k] = self.metrics_sum.get(k, np.zeros(())) + float(v)
        self.updates += 1

    def state(self) -> dict:
        return {k: (dict(v) if isinstance(v, dict) else np.asarray(v)) for k, v in vars(self).items()}

    def load(self, d: dict):
        for k, v in d.items():
            setattr(self, k, {kk: np.asarray(vv) for kk, vv in v.items()} if k == "metrics_sum"
                    else np.array(v, np.float64))


# -- the sinks ---------------------------------------------------------------------

class Logger:
    """TensorBoard, metrics.jsonl and the console read the same dict per report."""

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

    def write(self, row: dict, total: int, rate: float):
        step = row["step"]
        for k, v in row.items():
            if "/" in k and v is not None:
                self.writer.add_scalar(k, v, step, walltime=row["wall_time"])
        with open(self.jsonl, "a") as f:
            f.write(json.dumps(row) + "\n")
        reward = row.get("Environment/Cumulative Reward")
        if reward is not None:
            self.last_reward = reward
        eta = (total - step) / rate if rate > 0 else float("inf")
        self.progress(f"step {step:,}/{total:,} ({100 * step / total:.0f}%)  {rate:,.0f} steps/s  "
                      f"ETA {_duration(eta)}  reward {self.last_reward:.3f}  "
                      f"length {row.get('Environment/Episode Length') or float('nan'):.0f}")

    def close(self):
        self.writer.close()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds)
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


LR_MIN, LR_MAX = 1e-5, 1e-2  # the adaptive schedule's bounds


def adapt_lr_scale(cfg: Config, scale: float, kl: float) -> float:
    """The learning-rate factor after an iteration whose KL was ``kl`` (cfg.kl_target)."""
    if cfg.kl_target <= 0 or not math.isfinite(kl):
        return scale
    if kl > 2.0 * cfg.kl_target:
        scale /= 1.5
    elif kl < 0.5 * cfg.kl_target:
        scale *= 1.5
    return _bounded_scale(cfg, scale)


def _bounded_scale(cfg: Config, scale: float) -> float:
    """``scale`` within the adaptive schedule's step-size bounds [LR_MIN, LR_MAX]."""
    return min(max(scale, LR_MIN / cfg.learning_rate), LR_MAX / cfg.learning_rate)


def finish(cfg: Config, step: int, stop, save: Callable[[], None],
           progress: Callable[[str], None]) -> bool:
    """After the iterations: checkpoint and say so if the run stopped early; True then."""
    stopped = step < cfg.iterations * cfg.buffer_size
    if stopped:
        save()
        why = signal.Signals(stop.signum).name if stop.signum else "stop_at"
        progress(f"stopped ({why}) at step {step:,}; checkpoint written, continue with --resume")
    return stopped


def report_row(stats: Stats, env: Env, step: int, lr: float, wall: float) -> dict:
    """The report's dict: ML-Agents' names and ours (docs/training.md lists them)."""
    m = {k: float(v / max(stats.updates, 1)) for k, v in stats.metrics_sum.items()}
    n = max(float(stats.samples), 1.0)
    episodes = float(stats.episodes)
    seconds = float(stats.collect_s + stats.learn_s)
    row = {
        "step": step, "wall_time": time.time(), "elapsed_s": wall,
        "Environment/Cumulative Reward": float(stats.returns_sum / episodes) if episodes else None,
        "Environment/Episode Length": float(stats.lengths_sum / episodes) if episodes else None,
        "Environment/Episodes": episodes,
        "Policy/Entropy": m.get("entropy"),
        "Policy/Learning Rate": lr,
        "Policy/Value Estimate": m.get("value_estimate"),
        "Losses/Policy Loss": m.get("policy_loss"),
        "Losses/Value Loss": m.get("value_loss"),
        "Losses/approx_kl": m.get("approx_kl"),
        "Losses/kl": m.get("kl"),
        "Losses/clipfrac": m.get("clipfrac"),
        "Losses/explained_variance": m.get("explained_variance"),
        "Losses/grad_norm": m.get("grad_norm"),
    }
    for i, name in enumerate(env.term_names):
        row[f"Rewards/{name}"] = float(stats.term_sum[i] / n)
        row[f"Rewards/{name}/satisfied"] = float(stats.sat_sum[i] / n)
    for i, label in enumerate(env.item_labels):
        row[f"Tracking/{label}"] = float(stats.err_sum[i] / n)
    row["Perf/steps_per_s"] = float(stats.samples) / seconds if seconds > 0 else None
    row["Perf/collect_s"] = float(stats.collect_s)
    row["Perf/learn_s"] = float(stats.learn_s)
    row["Env/diverged_resets"] = env.diverged_resets
    return row


# -- signals -----------------------------------------------------------------------

class StopFlag:
    """SIGINT/SIGTERM ask the loop to checkpoint and stop after the current iteration;
    a second signal stops at once."""

    def __init__(self):
        self.signum: int | None = None

    def __call__(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        print(f"\n{signal.Signals(signum).name}: checkpointing after this iteration "
              "(again to stop at once)", file=sys.stderr, flush=True)

    @contextlib.contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        old = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)


# -- the run directory -------------------------------------------------------------

def _spec_difference(stored: dict, given: dict) -> str | None:
    for key in sorted(set(stored) | set(given)):
        if stored.get(key) != given.get(key):
            return key
    return None


def _check_resume(run_dir: Path, spec) -> None:
    spec_file = run_dir / "spec.yaml"
    if not spec_file.is_file():
        raise UsageError(f"{run_dir}: nothing to resume (no spec.yaml); drop --resume to start a run")
    stored = yaml.safe_load(spec_file.read_text()) or {}
    given = yaml.safe_load(spec_lib.dump(spec)) or {}
    if (key := _spec_difference(stored, given)) is not None:
        raise UsageError(f"{spec_file} differs from the given spec in '{key}': resume with the "
                         "spec the run was trained on, or start a new --run-dir")


def _check_fresh(run_dir: Path) -> None:
    if run_dir.exists() and (not run_dir.is_dir() or any(run_dir.iterdir())):
        raise UsageError(f"{run_dir} is not empty: pass --resume to continue its training, "
                         "or choose a new --run-dir")


# -- the loop ----------------------------------------------------------------------

def loop_schedule(cfg: Config, start_step: int, state_dict: dict | None,
                  report_steps: int, checkpoint_steps: int) -> tuple[int, int, int, float]:
    """(report every, checkpoint every, first iteration, lr scale) of a training loop,
    in iterations; the lr scale is the checkpoint's when resuming (see
    :func:`resumed_lr_scale`). Shared by the CPU and MJX loops."""
    lr_scale = 1.0
    if state_dict is not None:
        run = state_dict["run"]
        lr_scale = resumed_lr_scale(cfg, float(run.get("lr_scale", 1.0)), start_step,
                                    int(run["steps"]))
    return (max(1, round(report_steps / cfg.buffer_size)),
            max(1, round(checkpoint_steps / cfg.buffer_size)),
            start_step // cfg.buffer_size, lr_scale)


def resumed_lr_scale(cfg: Config, scale: float, step: int, trained_steps: int) -> float:
    """The learning-rate factor a resumed run starts from.

    The step size is ``learning_rate * scale * (1 - step / steps)``. Resumed with the
    same ``steps``, the checkpoint's factor goes on unchanged (an exact resume). A run
    extended to more steps recomputes the linear decay over the new total, which, for
    the fixed schedule, is ML-Agents' rule. With the adaptive schedule
    (``kl_target``), the factor had grown to make up for the decay and hits its ceiling
    as the decay reaches 0 at the end of a run, so recomputing the decay alone would
    jump the step size up to a hundred times what it was, and the first updates would
    undo what the run had learned. Instead the step size the run ended with is kept,
    within the schedule's bounds, and the adaptation takes it from there.
    """
    if cfg.kl_target <= 0 or trained_steps == cfg.steps:
        return scale
    ended = cfg.learning_rate * scale * max(0.0, 1.0 - step / trained_steps)
    decay = 1.0 - step / cfg.steps
    if decay <= 0:  # nothing left to train
        return scale
    return _bounded_scale(cfg, ended / (cfg.learning_rate * decay))


def run_record(cfg: Config, lr_scale: float) -> dict:
    """The checkpoint's "run" entry: what a resume checks and restores."""
    return {"steps": cfg.steps, "envs": cfg.envs, "seed": cfg.seed,
            "config": _config_tree(cfg), "lr_scale": lr_scale}


def _config_tree(cfg: Config) -> dict:
    tree = dataclasses.asdict(cfg)
    tree["hidden"] = np.asarray(cfg.hidden, np.int32)
    return tree


def _stored_config(cfg: Config, stored: dict) -> Config:
    """``cfg`` with the settings a run was trained with (all but ``steps``), so that a
    changed preset default cannot silently alter, or break, a resumed run."""
    kinds = {f.name: f.type for f in dataclasses.fields(Config)}
    cast = {"int": int, "float": float, "bool": bool, "str": str}
    kept = {k: (tuple(int(h) for h in np.asarray(v)) if k == "hidden" else cast[kinds[k]](v))
            for k, v in stored.items() if k in kinds and k != "steps"}
    return dataclasses.replace(cfg, **kept)


def _restore(learner: Learner, env: Env, stats: Stats, state_dict: dict, template: TrainingState):
    state = TrainingState(
        params=checkpoint.restore(template.params, state_dict["params"]),
        opt_state=checkpoint.restore(template.opt_state, state_dict["opt_state"]),
        normalizer=networks.Normalizer(*(jax.numpy.asarray(state_dict["normalizer"][k])
                                         for k in ("mean", "var", "count"))),
        key=jax.numpy.asarray(state_dict["key"], dtype=template.key.dtype))
    env.set_state(state_dict["env"])
    stats.load(state_dict["stats"])
    return state, np.asarray(state_dict["obs"], np.float32)


def collect(learner: Learner, env: Env, state: TrainingState, obs, buf: dict, stats: Stats):
    """Fill ``buf`` with T control steps of B characters under the current policy
    (float32 [T, B, ...] arrays, in place); returns the observations after the last."""
    k_collect = jax.random.fold_in(state.key, COLLECT_KEY)
    for t in range(buf["reward"].shape[0]):
        action, logp = learner.act(state.params, state.normalizer, obs, k_collect, t)
        action = np.asarray(action)
        next_obs, reward, terminated, truncated, info = env.step(action)
        buf["obs"][t], buf["action"][t], buf["logp"][t] = obs, action, logp
        buf["reward"][t], buf["terminated"][t], buf["truncated"][t] = reward, terminated, truncated
        buf["diverged"][t] = info["diverged"]
        buf["boot_value"][t] = 0.0
        if truncated.any():  # bootstrap from the episode's own last observation
            v = np.asarray(learner.value(state.params, state.normalizer, info["final_obs"]))
            buf["boot_value"][t] = np.where(truncated, v, 0.0)
        stats.record(reward, terminated, truncated, info)
        obs = next_obs
    return obs


def train(spec, run_dir, *, steps: int | None = None, envs: int | None = None,
          seed: int | None = None, resume: bool = False, stop_at: int | None = None,
          report_steps: int = REPORT_STEPS, checkpoint_steps: int = CHECKPOINT_STEPS,
          keep: int = KEEP, progress: Callable[[str], None] | None = None,
          backend: str | None = None) -> dict:
    """Train ``spec`` into ``run_dir``; returns {"step", "stopped", "config", "last"}.

    steps, envs, seed override the spec's ``training:`` (which overrides its preset).
    ``stop_at`` stops (with a checkpoint) once that many decisions are done, as an
    interruption would: the test of exact resume uses it. ``backend`` ("cpu" or
    "mjx") overrides the spec's ``physics.backend``; "mjx" trains on the device
    (:mod:`anima.ppo.device`).
    """
    if (backend or spec.physics.backend) == "mjx":
        from anima.ppo import device
        return device.train(spec, run_dir, steps=steps, envs=envs, seed=seed, resume=resume,
                            stop_at=stop_at, report_steps=report_steps,
                            checkpoint_steps=checkpoint_steps, keep=keep, progress=progress)
    progress = progress or (lambda line: print(line, flush=True))
    run_dir = Path(run_dir)
    start_step, state_dict = 0, None
    if resume:
        _check_resume(run_dir, spec)
        try:
            start_step, state_dict = checkpoint.load_latest(run_dir / "checkpoints")
        except checkpoint.CheckpointError as err:
            raise UsageError(str(err)) from None
        run = state_dict["run"]
        if "device" in state_dict["env"]:
            raise UsageError(f"{run_dir} was trained on the mjx backend: resume it with "
                             "--backend mjx")
        for name, given in (("envs", envs), ("seed", seed)):
            if given is not None and given != int(run[name]):
                raise UsageError(f"--{name} {given} differs from the run's {int(run[name])}; "
                                 f"resume without --{name}, or start a new --run-dir")
        envs, seed = int(run["envs"]), int(run["seed"])
        steps = steps if steps is not None else int(run["steps"])
    else:
        _check_fresh(run_dir)
    cfg = resolve(spec.training, steps=steps, envs=envs, seed=seed)
    if state_dict is not None and "config" in state_dict["run"]:  # the settings trained with
        cfg = _stored_config(cfg, state_dict["run"]["config"])
    if resume and start_step > cfg.iterations * cfg.buffer_size:
        raise UsageError(f"--steps {cfg.steps} is below the run's {start_step} steps done")

    env = Env(spec, cfg.envs, seed=cfg.seed)
    learner = Learner(cfg, env.obs_dim, env.action_dim)
    stats = Stats(cfg.envs, len(env.term_names), len(env.item_labels))
    state = learner.init(cfg.seed, mean_action=(rollout.hold_pose_action(env)
                                                if cfg.init_mean == "pose" else None))
    obs = env.reset(seed=cfg.seed)
    if state_dict is not None:
        state, obs = _restore(learner, env, stats, state_dict, state)
        progress(f"resuming {run_dir} at step {start_step:,} of {cfg.steps:,}"
                 if start_step < cfg.iterations * cfg.buffer_size else
                 f"{run_dir} is already trained to step {start_step:,} (--steps to go further)")
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "spec.yaml").write_text(spec_lib.dump(spec))

    T, B = cfg.unroll, cfg.envs
    buf = {"obs": np.zeros((T, B, env.obs_dim), np.float32),
           "action": np.zeros((T, B, env.action_dim), np.float32),
           **{k: np.zeros((T, B), np.float32) for k in
              ("logp", "reward", "terminated", "truncated", "diverged", "boot_value")}}
    report_every, ckpt_every, first_it, lr_scale = loop_schedule(
        cfg, start_step, state_dict, report_steps, checkpoint_steps)
    step = start_step

    def save():
        pol = policy_lib.Policy(spec, state.params, state.normalizer, cfg.hidden, step)
        extra = {"opt_state": state.opt_state, "key": np.asarray(state.key), "obs": obs,
                 "env": env.get_state(), "stats": stats.state(),
                 "run": run_record(cfg, lr_scale)}
        policy_lib.save(run_dir, pol, extra, keep=keep)

    logger = Logger(run_dir, start_step, progress)
    stop = StopFlag()
    wall0 = time.perf_counter()
    try:
        with stop.installed():
            for it in range(first_it, cfg.iterations):
                if stop.signum is not None or (stop_at is not None and step >= stop_at):
                    break
                lr = cfg.learning_rate * lr_scale * max(0.0, 1.0 - step / cfg.steps)
                t0 = time.perf_counter()
                obs = collect(learner, env, state, obs, buf, stats)  # T steps of B characters
                t1 = time.perf_counter()
                # learn: GAE, epochs × minibatches, normalizer (one jitted call)
                data = Rollout(last_obs=obs, **buf)
                state, metrics = learner.update(state, data, np.float32(lr))
                metrics = jax.device_get(metrics)
                stats.record_update(metrics)
                lr_scale = adapt_lr_scale(cfg, lr_scale, float(metrics["kl"]))
                t2 = time.perf_counter()
                stats.collect_s += t1 - t0
                stats.learn_s += t2 - t1
                step += cfg.buffer_size
                last = it + 1 == cfg.iterations
                if (it + 1) % report_every == 0 or last:
                    row = report_row(stats, env, step, lr, time.perf_counter() - wall0)
                    logger.write(row, cfg.steps, row["Perf/steps_per_s"] or 0.0)
                    stats.clear()
                if (it + 1) % ckpt_every == 0 or last:
                    save()
            stopped = finish(cfg, step, stop, save, progress)
    finally:
        logger.close()
        env.close()
    return {"step": step, "stopped": stopped, "signal": stop.signum, "config": cfg,
            "state": state}


def cli(args) -> int:
    """``anima train SPEC --run-dir DIR [--steps N] [--envs N] [--seed S] [--resume]``."""
    try:
        spec = spec_lib.load(Path(args.spec))
    except spec_lib.SpecError as err:
        raise UsageError(f"{args.spec}: {err}") from None
    out = train(spec, args.run_dir, steps=args.steps, envs=args.envs, seed=args.seed,
                resume=args.resume, backend=getattr(args, "backend", None))
    if out["signal"] is not None:
        return 128 + int(out["signal"])
    return 0
