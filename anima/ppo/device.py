"""Training on the device: the rollout as one jitted ``lax.scan``, over MJX.

With ``--backend mjx`` (or ``physics.backend: mjx``), :func:`anima.train.train`
hands over to :func:`train` here. An iteration is two jitted calls and no host
round trip per control step:

- :meth:`DeviceRollout.collect`: a ``lax.scan`` over the unroll of
  policy act → :func:`anima.env.controls` → MJX step (:class:`anima.physics.mjx.Physics`)
  → :func:`anima.env.evaluate` (info, targets, rewards, terminations) →
  bootstrap values → per-simulation resets → :func:`anima.env.begin_episodes`
  (new targets, observations). The environment functions are the CPU path's
  own, not copies; only the host loop of :meth:`anima.env.Env.step` is
  rewritten as a scan body, in the same order.
- :meth:`anima.ppo.learner.Learner.update`: the same jitted PPO update.

Everything the CPU path reports is reported (metrics.jsonl, TensorBoard, the
console line), from sums accumulated on the device. Checkpoints are the CPU
path's (a policy trained here is evaluated, played and exported as any
other); the environment part of a checkpoint is the device carry, so
``--resume`` is exact here too. Differences from the CPU path: reset noise is
drawn from JAX's PRNG (not numpy's), and the physics is float32.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from anima import env as env_lib
from anima import policy as policy_lib
from anima import rollout as rollout_lib
from anima import spec as spec_lib
from anima import train as train_lib
from anima.errors import UsageError
from anima.ppo import checkpoint
from anima.ppo.learner import Learner, Rollout, TrainingState, resolve

RESET_KEY = 0x5E7  # fold-in constant of the reset-noise stream


class Carry(NamedTuple):
    """The environment between control steps, on the device."""

    data: object             # batched mjx.Data
    env: env_lib.EnvState
    obs: jax.Array           # float32 [B, O] observations in hand
    key: jax.Array           # reset noise
    ep_return: jax.Array     # float32 [B] running episode return
    ep_length: jax.Array     # float32 [B]


class Sums(NamedTuple):
    """What a rollout measured, summed over its steps (the report's accumulators)."""

    returns: jax.Array       # sum of finished episodes' returns
    lengths: jax.Array
    episodes: jax.Array
    samples: jax.Array
    terms: jax.Array         # [T]
    satisfied: jax.Array     # [T]
    errors: jax.Array        # [I]
    diverged: jax.Array


class DeviceRollout:
    """The jitted environment and rollout of one spec, ``nsim`` characters, on MJX.

    ``env`` is a CPU :class:`anima.env.Env` of the spec (one simulation is
    enough): its ``static`` tables, layout and model are what the device
    functions close over.
    """

    def __init__(self, env: env_lib.Env, nsim: int):
        from anima.physics.mjx import Physics

        self.env = env
        self.st = env.static
        self.nsim = int(nsim)
        self.physics = Physics(env.model, env.layout, env.substeps)
        lay = env.layout
        self._noise = float(env._noise)
        self._dof_adr = jnp.asarray(lay.dof_qpos_adr)
        self._lo = jnp.asarray(lay.dof_range[:, 0], jnp.float32)
        self._hi = jnp.asarray(lay.dof_range[:, 1], jnp.float32)
        self._qpos0 = jnp.asarray(lay.qpos0, jnp.float32)
        self._qvel0 = jnp.asarray(lay.qvel0, jnp.float32)
        self.init = jax.jit(self._init)
        self.step = jax.jit(self._step)

    # -- the environment, as pure functions ---------------------------------------

    def _initial_qpos(self, key):
        """[B, nq] the initial state with uniform noise on the joint angles (as Env)."""
        qpos = jnp.broadcast_to(self._qpos0, (self.nsim, self._qpos0.size))
        if self._noise > 0:
            adr = self._dof_adr
            noise = jax.random.uniform(key, (self.nsim, adr.size), minval=-self._noise,
                                       maxval=self._noise)
            qpos = qpos.at[:, adr].set(jnp.clip(qpos[:, adr] + noise, self._lo, self._hi))
        return qpos

    def _init(self, seed) -> Carry:
        """Every simulation at the start of an episode (Env.reset)."""
        b, st = self.nsim, self.st
        key = jax.random.PRNGKey(seed)
        k_reset = jax.random.fold_in(key, RESET_KEY)
        k_reset, k = jax.random.split(k_reset)
        everyone = jnp.ones(b, bool)
        qvel = jnp.broadcast_to(self._qvel0, (b, self._qvel0.size))
        data = self.physics.reset(self.physics.blank(b), everyone, self._initial_qpos(k), qvel)
        c, na = st.targets.size, st.actions.full_dim
        hold, held = self.env._holds
        es = env_lib.EnvState(
            key=key, t=jnp.zeros(b, jnp.int32),
            target=jnp.zeros((b, c)), phase=jnp.zeros((b, c)),
            action=jnp.zeros((b, na)), prev_action=jnp.zeros((b, na)),
            hold=jnp.asarray(hold), held=jnp.asarray(held))
        es, obs = env_lib.begin_episodes(st, es, self.physics.raw(data), everyone)
        zeros = jnp.zeros(b, jnp.float32)
        return Carry(data, es, obs, k_reset, zeros, zeros)

    def _step(self, carry: Carry, action):
        """One control step of every simulation (Env.step, same order): returns
        (carry, (reward, terminated, truncated, diverged, final_obs, out))."""
        st, phys = self.st, self.physics
        full, pd_target, strength = env_lib.controls(st, action)
        data, diverged = phys.step(carry.data, pd_target, strength)
        raw = phys.raw(data)
        es, out = env_lib.evaluate(st, carry.env, raw, full)
        terminated = out.terminated & ~diverged
        truncated = out.truncated | diverged
        done = terminated | truncated
        final_obs = env_lib.observe(st, es, raw)
        key, k = jax.random.split(carry.key)
        qvel = jnp.broadcast_to(self._qvel0, (self.nsim, self._qvel0.size))
        data = phys.reset(data, done, self._initial_qpos(k), qvel)
        es, obs = env_lib.begin_episodes(st, es, phys.raw(data), done)
        reward = jnp.where(diverged, 0.0, out.reward).astype(jnp.float32)
        new = carry._replace(data=data, env=es, obs=obs, key=key)
        return new, (reward, terminated, truncated, diverged, final_obs, out)

    # -- the rollout ---------------------------------------------------------------

    def collect(self, learner: Learner, state: TrainingState, carry: Carry, unroll: int):
        """``unroll`` control steps of every character under the current policy,
        one scan: returns (carry, Rollout, Sums). Traceable; see :meth:`collector`."""
        k_collect = jax.random.fold_in(state.key, train_lib.COLLECT_KEY)

        def body(c: Carry, t):
            obs = c.obs
            action, logp = learner._act(state.params, state.normalizer, obs, k_collect, t)
            c, (reward, terminated, truncated, diverged, final_obs, out) = self._step(c, action)
            boot = jnp.where(truncated, learner._value(state.params, state.normalizer, final_obs), 0.0)
            done = terminated | truncated
            ep_return = c.ep_return + reward
            ep_length = c.ep_length + 1.0
            ended = (done & ~diverged).astype(jnp.float32)
            sums = Sums(
                returns=(ep_return * ended).sum(), lengths=(ep_length * ended).sum(),
                episodes=ended.sum(), samples=jnp.float32(reward.size),
                terms=out.terms.sum(0), satisfied=(out.r_norm >= 1.0 - 1e-6).sum(0).astype(jnp.float32),
                errors=out.errors.sum(0), diverged=diverged.sum().astype(jnp.float32))
            c = c._replace(ep_return=jnp.where(done, 0.0, ep_return),
                           ep_length=jnp.where(done, 0.0, ep_length))
            f32 = lambda x: x.astype(jnp.float32)  # noqa: E731
            row = (obs, action, logp, reward, f32(terminated), f32(truncated), f32(diverged), boot)
            return c, (row, sums)

        carry, (rows, sums) = jax.lax.scan(body, carry, jnp.arange(unroll))
        obs, action, logp, reward, terminated, truncated, diverged, boot = rows
        data = Rollout(obs=obs, last_obs=carry.obs, action=action, logp=logp, reward=reward,
                       terminated=terminated, truncated=truncated, diverged=diverged,
                       boot_value=boot)
        return carry, data, jax.tree.map(lambda x: x.sum(0), sums)

    def collector(self, learner: Learner, unroll: int):
        """``collect`` jitted for one learner: (state, carry) -> (carry, Rollout, Sums)."""
        return jax.jit(functools.partial(self.collect, learner, unroll=unroll))


# -- the training loop -------------------------------------------------------------

def _add(stats: train_lib.Stats, sums: Sums, seconds: float) -> None:
    s = jax.device_get(sums)
    stats.returns_sum += s.returns
    stats.lengths_sum += s.lengths
    stats.episodes += s.episodes
    stats.samples += s.samples
    stats.term_sum += s.terms
    stats.sat_sum += s.satisfied
    stats.err_sum += s.errors
    stats.collect_s += seconds


def _carry_tree(carry: Carry) -> dict:
    """The device carry as a checkpointable dict of numpy arrays."""
    return {f"{i:04d}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(carry))}


def _carry_restore(template: Carry, tree: dict) -> Carry:
    leaves, treedef = jax.tree.flatten(template)
    if len(tree) != len(leaves):
        raise UsageError("the checkpoint's environment state is not an MJX run's of this spec; "
                         "resume it with the backend it was trained with")
    new = [jnp.asarray(np.asarray(tree[f"{i:04d}"]), dtype=x.dtype).reshape(x.shape)
           for i, x in enumerate(leaves)]
    return jax.device_put(jax.tree.unflatten(treedef, new), jax.devices()[0])


def train(spec, run_dir, *, steps: int | None = None, envs: int | None = None,
          seed: int | None = None, resume: bool = False, stop_at: int | None = None,
          report_steps: int = train_lib.REPORT_STEPS,
          checkpoint_steps: int = train_lib.CHECKPOINT_STEPS, keep: int = train_lib.KEEP,
          progress: Callable[[str], None] | None = None) -> dict:
    """:func:`anima.train.train` on MJX, the rollout and the update jitted on the device."""
    from anima.physics import mjx as mjx_lib

    why = mjx_lib.import_error()
    if why:
        raise UsageError(why)
    progress = progress or (lambda line: print(line, flush=True))
    run_dir = Path(run_dir)
    start_step, state_dict = 0, None
    if resume:
        train_lib._check_resume(run_dir, spec)
        try:
            start_step, state_dict = checkpoint.load_latest(run_dir / "checkpoints")
        except checkpoint.CheckpointError as err:
            raise UsageError(str(err)) from None
        run = state_dict["run"]
        for name, given in (("envs", envs), ("seed", seed)):
            if given is not None and given != int(run[name]):
                raise UsageError(f"--{name} {given} differs from the run's {int(run[name])}; "
                                 f"resume without --{name}, or start a new --run-dir")
        if "device" not in state_dict["env"]:
            raise UsageError(f"{run_dir} was trained on the CPU backend: resume it with "
                             "--backend cpu")
        envs, seed = int(run["envs"]), int(run["seed"])
        steps = steps if steps is not None else int(run["steps"])
    else:
        train_lib._check_fresh(run_dir)
    cfg = resolve(spec.training, steps=steps, envs=envs, seed=seed)
    if state_dict is not None and "config" in state_dict["run"]:
        cfg = train_lib._stored_config(cfg, state_dict["run"]["config"])
    if resume and start_step > cfg.iterations * cfg.buffer_size:
        raise UsageError(f"--steps {cfg.steps} is below the run's {start_step} steps done")
    host_env = env_lib.Env(spec, 1, seed=cfg.seed)  # the static tables; never stepped
    problems = mjx_lib.unsupported(host_env.model)
    if problems:
        raise UsageError(problems[0])
    dev = DeviceRollout(host_env, cfg.envs)
    learner = Learner(cfg, host_env.obs_dim, host_env.action_dim)
    stats = train_lib.Stats(cfg.envs, len(host_env.term_names), len(host_env.item_labels))
    init_mean = getattr(cfg, "init_mean", "zero")
    state = learner.init(cfg.seed, **({"mean_action": rollout_lib.hold_pose_action(host_env)}
                                      if init_mean == "pose" else {}))
    progress(f"compiling the MJX rollout ({cfg.envs} characters x {cfg.unroll} steps) on "
             f"{jax.devices()[0].platform}")
    carry = dev.init(cfg.seed)
    if state_dict is not None:
        state, _ = _restore_learner(state, state_dict)
        carry = _carry_restore(carry, state_dict["env"]["device"])
        stats.load(state_dict["stats"])
        host_env.diverged_resets = int(np.asarray(state_dict["env"]["diverged_resets"]))
        progress(f"resuming {run_dir} at step {start_step:,} of {cfg.steps:,}"
                 if start_step < cfg.iterations * cfg.buffer_size else
                 f"{run_dir} is already trained to step {start_step:,} (--steps to go further)")
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "spec.yaml").write_text(spec_lib.dump(spec))
    collect = dev.collector(learner, cfg.unroll)

    report_every, ckpt_every, first_it, lr_scale = train_lib.loop_schedule(
        cfg, start_step, state_dict, report_steps, checkpoint_steps)
    step = start_step

    def save():
        pol = policy_lib.Policy(spec, state.params, state.normalizer, cfg.hidden, step)
        extra = {"opt_state": state.opt_state, "key": np.asarray(state.key),
                 "obs": np.asarray(carry.obs),
                 "env": {"device": _carry_tree(carry), "diverged_resets": host_env.diverged_resets},
                 "stats": stats.state(),
                 "run": train_lib.run_record(cfg, lr_scale)}
        policy_lib.save(run_dir, pol, extra, keep=keep)

    logger = train_lib.Logger(run_dir, start_step, progress)
    stop = train_lib.StopFlag()
    wall0 = time.perf_counter()
    try:
        with stop.installed():
            for it in range(first_it, cfg.iterations):
                if stop.signum is not None or (stop_at is not None and step >= stop_at):
                    break
                lr = cfg.learning_rate * lr_scale * max(0.0, 1.0 - step / cfg.steps)
                t0 = time.perf_counter()
                carry, data, sums = collect(state, carry)
                jax.block_until_ready(data)
                t1 = time.perf_counter()
                state, metrics = learner.update(state, data, np.float32(lr))
                metrics = jax.device_get(metrics)
                stats.record_update(metrics)
                lr_scale = train_lib.adapt_lr_scale(cfg, lr_scale, float(metrics["kl"]))
                t2 = time.perf_counter()
                _add(stats, sums, t1 - t0)
                stats.learn_s += t2 - t1
                host_env.diverged_resets += int(jax.device_get(sums.diverged))
                step += cfg.buffer_size
                last = it + 1 == cfg.iterations
                if (it + 1) % report_every == 0 or last:
                    row = train_lib.report_row(stats, host_env, step, lr, time.perf_counter() - wall0)
                    row["backend"] = "mjx"
                    logger.write(row, cfg.steps, row["Perf/steps_per_s"] or 0.0)
                    stats.clear()
                if (it + 1) % ckpt_every == 0 or last:
                    save()
            stopped = train_lib.finish(cfg, step, stop, save, progress)
    finally:
        logger.close()
        host_env.close()
    return {"step": step, "stopped": stopped, "signal": stop.signum, "config": cfg,
            "state": state}


def _restore_learner(template: TrainingState, state_dict: dict):
    from anima.ppo import networks

    state = TrainingState(
        params=checkpoint.restore(template.params, state_dict["params"]),
        opt_state=checkpoint.restore(template.opt_state, state_dict["opt_state"]),
        normalizer=networks.Normalizer(*(jnp.asarray(state_dict["normalizer"][k])
                                         for k in ("mean", "var", "count"))),
        key=jnp.asarray(state_dict["key"], dtype=template.key.dtype))
    return state, np.asarray(state_dict["obs"], np.float32)
