"""The PPO learner: settings, presets, the jitted acting and update functions.

The update is a ladder of scans, as in Brax: minibatch (one gradient step) →
epoch (a shuffled pass over the rollout) → iteration (GAE, then the epochs,
then the normalizer). Iterations are driven by the runner in :mod:`anima.train`,
over a collector that fills a :class:`Rollout`. Everything here is pure; the
training state is one :class:`TrainingState`.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from anima.errors import UsageError
from anima.ppo import checkpoint, losses, networks

MAX_GRAD_NORM = 0.5
VALUE_COEF = 0.5


@dataclasses.dataclass(frozen=True)
class Config:
    """PPO settings, resolved: preset, then the spec's ``training:``, then CLI flags."""

    steps: int              # decisions (one character, one control step) to train for
    envs: int               # characters simulated at once
    seed: int
    hidden: tuple[int, ...]
    learning_rate: float    # initial; decays linearly to 0 over ``steps``
    entropy_coef: float     # ML-Agents' beta
    clip_epsilon: float
    gae_lambda: float
    gamma: float
    batch_size: int         # minibatch size (ML-Agents' batch_size)
    unroll: int             # control steps collected per character per iteration
    epochs: int
    normalize: bool         # running observation normalization
    # the untrained policy's mean action: "pose" = the PD targets of the initial pose
    # at full strength (the last layer's bias), "zero" = mid-range targets at half
    # strength (ML-Agents' Walker)
    init_mean: str = "zero"
    # the untrained policy's standard deviation, in every action dimension (actions
    # span [-1, 1]); the spread is learned from there
    init_std: float = networks.INIT_STD
    # adaptive step size (rsl_rl's schedule): after each iteration the learning rate is
    # divided by 1.5 when the policy's KL divergence from the rollout's exceeded twice
    # this, multiplied by 1.5 when it stayed under half of it; 0 turns it off
    kl_target: float = 0.0
    # the value loss clipped around the acting value by clip_epsilon (ML-Agents',
    # CleanRL's and rsl_rl's form); False: the plain squared error (Stable-Baselines3's
    # default, Brax's)
    clip_value: bool = True

    @property
    def buffer_size(self) -> int:
        """Decisions per iteration (ML-Agents' buffer_size)."""
        return self.envs * self.unroll

    @property
    def minibatches(self) -> int:
        return max(1, self.buffer_size // self.batch_size)

    @property
    def minibatch_size(self) -> int:
        return min(self.batch_size, self.buffer_size)

    @property
    def iterations(self) -> int:
        return -(-self.steps // self.buffer_size)


# ML-Agents' Walker configuration, as the seed trained (its §5.1): batch 2048,
# buffer 20480, lr 3e-4 linear, beta 0.005, epsilon 0.2, lambda 0.95, 3 epochs,
# gamma 0.995, normalize, 3×512, 30M steps. ML-Agents cuts trajectories every
# 1000 steps (time_horizon) and bootstraps; here the buffer is 256 characters ×
# 80 steps, bootstrapped from the value at the end of each unroll.
WALKER = dict(steps=30_000_000, envs=256, seed=0, hidden=(512, 512, 512), learning_rate=3e-4,
              entropy_coef=0.005, clip_epsilon=0.2, gae_lambda=0.95, gamma=0.995,
              batch_size=2048, buffer_size=20480, epochs=3, normalize=True)

# Ours, for a 2-core CPU, tuned on the two-hand reaching task of tests/test_train.py
# (docs/training.md has the table): a 2×256 net (its update costs ~6x less per
# decision than 3×512, and it learned as fast as 2×128 per decision), short frequent
# updates (64 characters × 32 steps = 2048 decisions, 8 minibatches × 4 epochs), a
# larger step size and a shorter horizon (γ 0.97: about 0.8 s at 40 Hz); the step size
# adapted to a KL target of 0.02, searched on velocity-run's time to its bar
# (docs/benchmarks.md, "Time to skill").
FAST = dict(steps=2_000_000, envs=64, seed=0, hidden=(256, 256), learning_rate=1e-3,
            entropy_coef=0.0, clip_epsilon=0.2, gae_lambda=0.95, gamma=0.97,
            batch_size=256, unroll=32, epochs=4, normalize=True, kl_target=0.02)

PRESETS = {"walker": WALKER, "fast": FAST}


def resolve(training, steps: int | None = None, envs: int | None = None,
            seed: int | None = None) -> Config:
    """The Config of a spec's ``training`` section (anima.spec.Training) and CLI flags.

    ``buffer_size`` and ``unroll`` are two views of one setting: an explicit
    ``unroll`` wins; otherwise ``unroll = buffer_size / envs`` (rounded, at least 1).
    """
    given = {k: v for k, v in training.model_dump().items() if v is not None and k != "preset"}
    flags = {k: v for k, v in dict(steps=steps, envs=envs, seed=seed).items() if v is not None}
    merged = {**PRESETS[training.preset], **given, **flags}
    buffer = merged.pop("buffer_size", None)
    unroll = merged.pop("unroll", None)
    if "unroll" not in given and buffer is not None:
        unroll = max(1, round(buffer / merged["envs"]))
    cfg = Config(unroll=int(unroll), **{k: merged[k] for k in (
        "steps", "envs", "seed", "learning_rate", "entropy_coef", "clip_epsilon", "gae_lambda",
        "gamma", "batch_size", "epochs", "normalize")}, hidden=tuple(merged["hidden"]),
        init_mean=merged.get("init_mean", "zero"), kl_target=float(merged.get("kl_target", 0.0)),
        init_std=float(merged.get("init_std", networks.INIT_STD)),
        clip_value=bool(merged.get("clip_value", True)))
    if cfg.batch_size > cfg.buffer_size:
        raise UsageError(f"training.batch_size ({cfg.batch_size}) must be at most the buffer "
                         f"(envs × unroll = {cfg.envs} × {cfg.unroll} = {cfg.buffer_size})")
    return cfg


class TrainingState(NamedTuple):
    """Everything the learner carries between iterations (a pytree of jax arrays)."""

    params: dict
    opt_state: optax.OptState
    normalizer: networks.Normalizer
    key: jax.Array


class Rollout(NamedTuple):
    """One iteration's transitions, time-major (T = unroll, B = envs)."""

    obs: jax.Array          # float32 [T, B, O] the observations acted on
    last_obs: jax.Array     # float32 [B, O] the observations after the last step
    action: jax.Array       # float32 [T, B, A] sampled actions (before the env's clip)
    logp: jax.Array         # float32 [T, B]
    reward: jax.Array       # float32 [T, B]
    terminated: jax.Array   # float32 [T, B] fell: bootstrap 0
    truncated: jax.Array    # float32 [T, B] time limit (or divergence): bootstrap boot_value
    diverged: jax.Array     # float32 [T, B] never trained on
    boot_value: jax.Array   # float32 [T, B] V(final observation) where truncated, else 0


def optimizer():
    """Gradient-norm clipping then Adam's scaling; the learning rate is applied by hand,
    so that its linear decay follows the step count (exact on resume)."""
    return optax.chain(optax.clip_by_global_norm(MAX_GRAD_NORM), optax.scale_by_adam(eps=1e-5))


def advantages(values, data: Rollout, gamma: float, lam: float):
    """GAE over a rollout with explicit bootstrapping; values float32 [T+1, B] are
    V(obs[0..T-1]) then V(last_obs). Returns (value, advantage, target, mask), [T, B] each.

    A truncated row's next value is its final observation's (``boot_value``), not
    that of the new episode its next observation belongs to; a terminated row's is
    0; a diverged row (reported as truncated) is masked out of the loss.
    """
    value = values[:-1]
    next_value = jnp.where(data.truncated > 0, data.boot_value, values[1:])
    done = jnp.maximum(data.terminated, data.truncated)
    advantage, target = losses.gae(data.reward, value, next_value, data.terminated, done, gamma, lam)
    return value, advantage, target, 1.0 - data.diverged


class Learner:
    """The jitted functions for one Config and one (obs_dim, action_dim)."""

    def __init__(self, cfg: Config, obs_dim: int, action_dim: int,
                 mirror: losses.Mirror | None = None):
        """``mirror``: the task's mirror symmetry, used as it says (:class:`losses.Mirror`)."""
        self.cfg, self.mirror = cfg, mirror
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.init_params, self.policy_apply, self.value_apply = networks.make(
            obs_dim, action_dim, cfg.hidden, cfg.init_std)
        self.tx = optimizer()
        self.loss = functools.partial(
            losses.ppo_loss, policy_apply=self.policy_apply, value_apply=self.value_apply,
            clip_epsilon=cfg.clip_epsilon, entropy_coef=cfg.entropy_coef, value_coef=VALUE_COEF,
            clip_value=cfg.clip_value, mirror=mirror)
        self.act = jax.jit(self.sample_action)
        self.value = jax.jit(self.state_value)
        self.update = jax.jit(self._update)

    def init(self, seed: int, mean_action=None) -> TrainingState:
        """Fresh parameters; ``mean_action`` [A], if given, becomes the untrained
        policy's mean (the bias of its last layer, whose weights start near 0)."""
        key, k_init = jax.random.split(jax.random.PRNGKey(seed))
        params = self.init_params(k_init)
        if mean_action is not None:
            layers = params["policy"]["params"]
            last = f"Dense_{len(layers) - 1}"
            layers = {**layers, last: {**layers[last],
                                       "bias": jnp.asarray(mean_action, jnp.float32)}}
            params = {**params, "policy": {**params["policy"], "params": layers}}
        return TrainingState(params, self.tx.init(params),
                             networks.normalizer_init(self.obs_dim), key)

    # -- acting (one call per control step) --------------------------------

    def restore(self, template: TrainingState, tree: dict) -> TrainingState:
        """The training state stored in a checkpoint's ``tree`` (its "params",
        "opt_state", "normalizer" and "key"), shaped as ``template``."""
        return TrainingState(
            params=checkpoint.restore(template.params, tree["params"]),
            opt_state=checkpoint.restore(template.opt_state, tree["opt_state"]),
            normalizer=networks.Normalizer(*(jnp.asarray(tree["normalizer"][k])
                                             for k in ("mean", "var", "count"))),
            key=jnp.asarray(tree["key"], dtype=template.key.dtype))

    # -- acting: pure, traceable (a device collector calls them inside its scan);
    # ``act`` and ``value`` are their jitted forms for a host loop

    def sample_action(self, params, norm, obs, key, t):
        """Sample actions for observations float32 [B, O]: (action [B, A], logp [B])."""
        mean, log_std = self.policy_apply(params, networks.normalize(norm, obs))
        noise = jax.random.normal(jax.random.fold_in(key, t), mean.shape)
        action = mean + jnp.exp(log_std) * noise
        return action, losses.gaussian_logp(mean, log_std, action)

    def state_value(self, params, norm, obs):
        """V(obs) [B] for observations [B, O]."""
        return self.value_apply(params, networks.normalize(norm, obs))

    # -- the update: iteration → epoch → minibatch -------------------------

    def _update(self, state: TrainingState, data: Rollout, learning_rate):
        """One PPO iteration over ``data``: (state, metrics of scalars)."""
        cfg = self.cfg
        params, norm = state.params, state.normalizer
        key, k_epochs = jax.random.split(state.key)

        all_obs = jnp.concatenate([data.obs, data.last_obs[None]], 0)
        values = self.value_apply(params, networks.normalize(norm, all_obs))  # [T+1, B]
        value, advantage, target, mask = advantages(values, data, cfg.gamma, cfg.gae_lambda)
        flat = lambda x: x.reshape((-1,) + x.shape[2:])  # noqa: E731
        batch = losses.Batch(flat(data.obs), flat(data.action), flat(data.logp), flat(value),
                             flat(advantage), flat(target), flat(mask))
        n_mb, mb = cfg.minibatches, cfg.minibatch_size

        def minibatch_step(carry, idx):
            params, opt_state = carry
            mb_batch = jax.tree.map(lambda x: x[idx], batch)
            grads, metrics = jax.grad(self.loss, has_aux=True)(params, norm, mb_batch)
            updates, opt_state = self.tx.update(grads, opt_state, params)
            params = optax.apply_updates(params, jax.tree.map(lambda u: -learning_rate * u, updates))
            metrics["grad_norm"] = optax.tree.norm(grads)
            return (params, opt_state), metrics

        def epoch_step(carry, k):
            perm = jax.random.permutation(k, batch.obs.shape[0])[:n_mb * mb].reshape(n_mb, mb)
            return jax.lax.scan(minibatch_step, carry, perm)

        (new_params, opt_state), metrics = jax.lax.scan(
            epoch_step, (params, state.opt_state), jax.random.split(k_epochs, cfg.epochs))
        metrics = jax.tree.map(jnp.mean, metrics)
        # KL(rollout policy || updated policy) of the diagonal Gaussians, mean over the buffer
        obs_n = networks.normalize(norm, batch.obs)
        m0, s0 = self.policy_apply(params, obs_n)
        m1, s1 = self.policy_apply(new_params, obs_n)
        kl = s1 - s0 + (jnp.exp(2 * s0) + (m0 - m1) ** 2) / (2 * jnp.exp(2 * s1)) - 0.5
        metrics["kl"] = jnp.sum(jnp.sum(kl, -1) * batch.mask) / jnp.maximum(batch.mask.sum(), 1.0)
        params = new_params
        metrics["value_estimate"] = jnp.sum(value * mask) / jnp.maximum(mask.sum(), 1.0)
        metrics["explained_variance"] = losses.explained_variance(value, target, mask)
        if cfg.normalize:
            seen = flat(data.obs)
            if self.mirror is not None and self.mirror.augment:  # it trained on both
                seen = jnp.concatenate([seen, self.mirror.obs(seen)], 0)
            norm = networks.normalizer_update(norm, seen)
        return TrainingState(params, opt_state, norm, key), metrics
