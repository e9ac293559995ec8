"""The host collector: an :class:`anima.env.Env` stepped from Python, one control
step at a time, the policy acting through the learner's jitted functions.

It trains on the CPU backend (``mujoco.batch``), whose physics runs outside JAX.
"""

from __future__ import annotations

import jax
import numpy as np

from anima.env import Env
from anima.ppo.learner import Learner, Rollout, TrainingState
from anima.train.tally import EpisodeSums, no_sums, step_sums

COLLECT_KEY = 0x5EED  # fold-in constant separating the acting key from the update's


class HostCollector:
    """``nsim`` characters of ``spec`` on the CPU backend."""

    backend = "cpu"

    def __init__(self, spec, nsim: int, seed: int):
        self.env = Env(spec, nsim, seed=seed, perturbations=spec.perturbations)
        self.tables = self.env.tables
        self.obs = self.env.reset(seed=seed)
        self.ep_return = np.zeros(nsim)  # float64 [B] the running episodes'
        self.ep_length = np.zeros(nsim)
        self._learner: Learner | None = None
        self._buf: dict[str, np.ndarray] = {}

    @property
    def diverged_resets(self) -> int:
        return self.env.diverged_resets

    def prepare(self, learner: Learner, unroll: int) -> None:
        """Collect for ``learner``, ``unroll`` control steps per iteration."""
        self._learner = learner
        t, b, env = unroll, self.env.nsim, self.env
        self._buf = {"obs": np.zeros((t, b, env.obs_dim), np.float32),
                     "action": np.zeros((t, b, env.action_dim), np.float32),
                     **{k: np.zeros((t, b), np.float32) for k in
                        ("logp", "reward", "terminated", "truncated", "diverged", "boot_value")}}

    def collect(self, state: TrainingState) -> tuple[Rollout, EpisodeSums]:
        """One iteration's transitions under the current policy (float32 [T, B, ...])."""
        buf, learner, env = self._buf, self._learner, self.env
        k_collect = jax.random.fold_in(state.key, COLLECT_KEY)
        sums = no_sums(len(env.term_names), len(env.item_labels))
        for t in range(buf["reward"].shape[0]):
            action, logp = learner.act(state.params, state.normalizer, self.obs, k_collect, t)
            action = np.asarray(action)
            next_obs, reward, terminated, truncated, info = env.step(action)
            buf["obs"][t], buf["action"][t], buf["logp"][t] = self.obs, action, logp
            buf["reward"][t], buf["terminated"][t], buf["truncated"][t] = reward, terminated, truncated
            buf["diverged"][t] = info["diverged"]
            buf["boot_value"][t] = 0.0
            if truncated.any():  # bootstrap from the episode's own last observation
                v = np.asarray(learner.value(state.params, state.normalizer, info["final_obs"]))
                buf["boot_value"][t] = np.where(truncated, v, 0.0)
            step, self.ep_return, self.ep_length = step_sums(
                self.ep_return, self.ep_length, reward, terminated, truncated, info["diverged"],
                terms=info["terms"], r_norm=info["r_norm"], errors=info["errors"])
            sums = sums + step
            self.obs = next_obs
        return Rollout(last_obs=self.obs, **buf), sums

    def set_lock_strength(self, strength: float) -> None:
        """The locks' strength for the next iterations (``Backend.set_lock_strength``)."""
        self.env.backend.set_lock_strength(strength)

    def get_state(self) -> dict:
        """The environment's full state, the observations in hand and the running episodes."""
        return {**self.env.get_state(), "obs": self.obs, "ep_return": self.ep_return,
                "ep_length": self.ep_length}

    def set_state(self, d: dict) -> None:
        self.env.set_state(d)
        self.obs = np.asarray(d["obs"], np.float32)
        self.ep_return = np.array(d["ep_return"], np.float64)
        self.ep_length = np.array(d["ep_length"], np.float64)

    def close(self) -> None:
        self.env.close()

