"""The policy and value networks, and the running observation normalizer.

The policy is a Gaussian over the (symmetry-reduced) action space: an MLP gives
the mean, a state-independent ``log_std`` vector the spread. The deterministic
action (evaluation, play, export) is ``clip(mean, -1, 1)``. Observations are
normalized by running statistics and clipped to ±``OBS_CLIP``.

Parameter layout (flax.linen), relied on by the ONNX export::

    params["policy"]["params"]["Dense_0" .. "Dense_<L>"]["kernel" | "bias"]
    params["value"]["params"]["Dense_0" .. "Dense_<L>"]["kernel" | "bias"]
    params["log_std"]                       float32 [A]

with swish (x · sigmoid(x)) between the Dense layers and none after the last.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

OBS_CLIP = 10.0
NORM_EPS = 1e-8
INIT_STD = math.exp(-0.5)  # the untrained policy's spread, about 0.61


class MLP(nn.Module):
    hidden: Sequence[int]
    out: int

    @nn.compact
    def __call__(self, x):
        for width in self.hidden:
            x = nn.swish(nn.Dense(width)(x))
        return nn.Dense(self.out, kernel_init=nn.initializers.orthogonal(0.01))(x)


class Normalizer(NamedTuple):
    """Running mean and variance of observations (Welford, batched)."""

    mean: jax.Array   # float32 [O]
    var: jax.Array    # float32 [O]
    count: jax.Array  # float32 []


def normalizer_init(obs_dim: int) -> Normalizer:
    # explicit dtypes: no weak types, which would make jitted users compile twice
    return Normalizer(jnp.zeros(obs_dim, jnp.float32), jnp.ones(obs_dim, jnp.float32),
                      jnp.array(1e-4, jnp.float32))


def normalizer_update(norm: Normalizer, batch) -> Normalizer:
    """Fold a batch of observations [N, O] into the running statistics."""
    n = batch.shape[0]
    b_mean, b_var = batch.mean(0), batch.var(0)
    total = norm.count + n
    delta = b_mean - norm.mean
    mean = norm.mean + delta * n / total
    m2 = norm.var * norm.count + b_var * n + delta**2 * norm.count * n / total
    return Normalizer(mean, m2 / total, total)


def normalize(norm: Normalizer, obs):
    return jnp.clip((obs - norm.mean) / jnp.sqrt(norm.var + NORM_EPS), -OBS_CLIP, OBS_CLIP)


def make(obs_dim: int, action_dim: int, hidden: Sequence[int], init_std: float = INIT_STD):
    """(init(key) -> params, policy_apply, value_apply) for the given sizes; the
    untrained policy's spread is ``init_std`` in every action dimension."""
    policy, value = MLP(tuple(hidden), action_dim), MLP(tuple(hidden), 1)

    def init(key):
        kp, kv = jax.random.split(key)
        dummy = jnp.zeros((1, obs_dim))
        return {"policy": policy.init(kp, dummy), "value": value.init(kv, dummy),
                "log_std": jnp.full(action_dim, math.log(init_std), jnp.float32)}

    def policy_apply(params, obs_n):
        """Normalized observations [..., O] -> (mean [..., A], log_std [A])."""
        return policy.apply(params["policy"], obs_n), params["log_std"]

    def value_apply(params, obs_n):
        """Normalized observations [..., O] -> values [...]."""
        return value.apply(params["value"], obs_n)[..., 0]

    return init, policy_apply, value_apply


def deterministic_action(policy_apply, params, norm: Normalizer, obs):
    mean, _ = policy_apply(params, normalize(norm, obs))
    return jnp.clip(mean, -1.0, 1.0)
