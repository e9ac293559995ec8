"""PPO's pure functions: GAE and the clipped loss (CleanRL's order, Brax's form).

Every function here is pure jax.numpy: no state, no host work, jittable. The
loss returns ``(loss, metrics)``; its hyperparameters are bound with
``functools.partial`` by the learner.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

import numpy as np

from anima.ppo import networks

LOG_2PI = jnp.log(2.0 * jnp.pi)


class Batch(NamedTuple):
    """Flattened transitions a minibatch is drawn from (leading axis N)."""

    obs: jax.Array         # float32 [N, O] raw observations
    action: jax.Array      # float32 [N, A] the sampled (unclipped) actions
    logp: jax.Array        # float32 [N] their log-probability under the acting policy
    value: jax.Array       # float32 [N] V(obs) under the acting parameters
    advantage: jax.Array   # float32 [N] GAE advantages
    target: jax.Array      # float32 [N] value targets (advantage + value)
    mask: jax.Array        # float32 [N] 0 for transitions never to be trained on (diverged)


class Mirror(NamedTuple):
    """A task's mirror symmetry and how the learner uses it (RSL-RL's two ways).

    The mirrors of observations and actions are signed permutations,
    ``x -> x[..., index] * sign``. ``augment`` adds the mirror image of every
    minibatch to it; ``loss_weight`` weighs the mirror loss on the policy mean.
    """

    obs_index: np.ndarray   # int32 [O]
    obs_sign: np.ndarray    # float32 [O]
    act_index: np.ndarray   # int32 [A]
    act_sign: np.ndarray    # float32 [A]
    augment: bool = False
    loss_weight: float = 0.0

    def obs(self, x):
        return x[..., self.obs_index] * self.obs_sign

    def action(self, a):
        return a[..., self.act_index] * self.act_sign


def mirrored(batch: Batch, mirror: Mirror) -> Batch:
    """``batch`` followed by its mirror image (twice the transitions). A mirrored
    transition keeps its original's log-probability, value, advantage and target: the
    mirrored acting policy gives the mirrored action the same probability, and the
    mirrored state of a mirror-symmetric task the same returns."""
    image = batch._replace(obs=mirror.obs(batch.obs), action=mirror.action(batch.action))
    return jax.tree.map(lambda a, b: jnp.concatenate([a, b], 0), batch, image)


def gaussian_logp(mean, log_std, action):
    """log N(action; mean, exp(log_std)) summed over the action axis: [..., A] -> [...]."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z * z - log_std - 0.5 * LOG_2PI, axis=-1)


def gaussian_entropy(log_std):
    """Entropy of the diagonal Gaussian, a scalar (log_std is state-independent)."""
    return jnp.sum(log_std + 0.5 * (LOG_2PI + 1.0))


def gae(reward, value, next_value, terminated, done, gamma: float, lam: float):
    """Generalized advantage estimation, backwards in time. All arrays float32 [T, B].

    reward[t]      r_t
    value[t]       V(s_t)
    next_value[t]  V(s_{t+1}) of the *same* episode: the next observation's value,
                   or, at a time-limit truncation, the value of the episode's final
                   observation (``info["final_obs"]``): explicit bootstrapping
    terminated[t]  1 where s_{t+1} is terminal: its value is 0 by definition
    done[t]        1 where the episode ended at t (terminated or truncated): the
                   advantage recursion stops there

        δ_t = r_t + γ (1 − terminated_t) V(s_{t+1}) − V(s_t)
        A_t = δ_t + γ λ (1 − done_t) A_{t+1}

    Returns (advantage, value target = advantage + value), both [T, B].
    """
    delta = reward + gamma * (1.0 - terminated) * next_value - value

    def backwards(carry, x):
        delta_t, done_t = x
        adv = delta_t + gamma * lam * (1.0 - done_t) * carry
        return adv, adv

    _, advantage = jax.lax.scan(backwards, jnp.zeros_like(delta[0]), (delta, done), reverse=True)
    return advantage, advantage + value


def ppo_loss(params, norm: networks.Normalizer, batch: Batch, *, policy_apply, value_apply,
             clip_epsilon: float, entropy_coef: float, value_coef: float = 0.5,
             normalize_advantage: bool = True, clip_value: bool = True,
             mirror: Mirror | None = None):
    """The clipped surrogate, the value loss (clipped unless ``clip_value`` is False)
    and the entropy bonus, plus, with a ``mirror``, its augmentation and its loss:
    (loss, metrics).

    The mirror loss is the mean squared gap, per action slot, between the policy's
    mean on the mirrored observations and the mirror of its mean on the observations,
    the latter held fixed (RSL-RL's form). Masked transitions (``batch.mask`` 0) carry
    no weight anywhere.
    """
    if mirror is not None and mirror.augment:
        batch = mirrored(batch, mirror)
    obs_n = networks.normalize(norm, batch.obs)
    mean, log_std = policy_apply(params, obs_n)
    value = value_apply(params, obs_n)
    w = batch.mask
    n = jnp.maximum(w.sum(), 1.0)
    avg = lambda x: jnp.sum(x * w) / n  # noqa: E731

    adv = batch.advantage
    if normalize_advantage:
        mu = avg(adv)
        adv = (adv - mu) / (jnp.sqrt(avg((adv - mu) ** 2)) + 1e-8)

    # policy: the clipped surrogate objective
    log_ratio = gaussian_logp(mean, log_std, batch.action) - batch.logp
    ratio = jnp.exp(log_ratio)
    pg_loss1 = -adv * ratio
    pg_loss2 = -adv * jnp.clip(ratio, 1.0 - clip_epsilon, 1.0 + clip_epsilon)
    pg_loss = avg(jnp.maximum(pg_loss1, pg_loss2))

    # value: squared error, clipped around the acting value (ML-Agents', CleanRL's) when asked
    v_loss_each = (value - batch.target) ** 2
    if clip_value:
        v_clipped = batch.value + jnp.clip(value - batch.value, -clip_epsilon, clip_epsilon)
        v_loss_each = jnp.maximum(v_loss_each, (v_clipped - batch.target) ** 2)
    v_loss = 0.5 * avg(v_loss_each)

    entropy = gaussian_entropy(log_std)
    loss = pg_loss + value_coef * v_loss - entropy_coef * entropy
    mirror_metrics = {}
    if mirror is not None:  # measured whenever there is a mirror, weighed when asked
        mirror_mean, _ = policy_apply(params, networks.normalize(norm, mirror.obs(batch.obs)))
        gap = mirror_mean - jax.lax.stop_gradient(mirror.action(mean))
        m_loss = avg(jnp.mean(gap * gap, -1))
        loss = loss + mirror.loss_weight * m_loss
        mirror_metrics["mirror_loss"] = m_loss
    metrics = {
        "policy_loss": pg_loss,
        "value_loss": v_loss,
        "entropy": entropy,
        "approx_kl": avg((ratio - 1.0) - log_ratio),  # the unbiased k3 estimator
        "clipfrac": avg((jnp.abs(ratio - 1.0) > clip_epsilon).astype(jnp.float32)),
        **mirror_metrics,
    }
    return loss, metrics


def explained_variance(pred, target, mask):
    """1 − Var[target − pred] / Var[target] over the unmasked entries (NaN-free)."""
    n = jnp.maximum(mask.sum(), 1.0)
    var = lambda x: jnp.sum(mask * (x - jnp.sum(mask * x) / n) ** 2) / n  # noqa: E731
    var_y = var(target)
    return jnp.where(var_y > 0, 1.0 - var(target - pred) / jnp.maximum(var_y, 1e-12), 0.0)
