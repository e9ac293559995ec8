"""Gymnasium adapters over :class:`anima.env.Env`, for interop with other RL code.

- :class:`VectorEnv`: all of the env's simulations as a ``gymnasium.vector.VectorEnv``
  with same-step autoreset (the final observations in ``infos["final_obs"]``).
- :class:`SingleEnv`: one simulation as a ``gymnasium.Env``; after an episode
  ends, call ``reset()`` as usual.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from anima.env import Env


def _spaces(env: Env) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs = gym.spaces.Box(-np.inf, np.inf, (env.obs_dim,), np.float32)
    act = gym.spaces.Box(-1.0, 1.0, (env.action_dim,), np.float32)
    return obs, act


class VectorEnv(gym.vector.VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, spec, num_envs: int = 64, seed: int = 0, nthread: int = 0):
        self.env = Env(spec, nsim=num_envs, seed=seed, nthread=nthread)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(self.env)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, (list, tuple)):
            seed = seed[0]
        return self.env.reset(seed).astype(np.float32), {}

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(
            np.asarray(actions, np.float32), final_obs="all")
        done = terminated | truncated
        infos = {"diverged": info["diverged"]}
        if done.any():
            infos["final_obs"] = np.where(done[:, None], info["final_obs"], 0.0).astype(np.float32)
            infos["_final_obs"] = done
        return obs.astype(np.float32), reward, terminated, truncated, infos

    def close_extras(self, **kwargs):
        self.env.close()


class SingleEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, spec, seed: int = 0):
        self.env = Env(spec, nsim=1, seed=seed)
        self.observation_space, self.action_space = _spaces(self.env)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.env.reset(seed)[0].astype(np.float32), {}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(
            np.asarray(action, np.float32).reshape(1, -1), final_obs="all")
        if terminated[0] or truncated[0]:
            obs = info["final_obs"]  # the episode's last state; reset() starts the next
        return (obs[0].astype(np.float32), float(reward[0]), bool(terminated[0]),
                bool(truncated[0]), {"diverged": bool(info["diverged"][0])})

    def close(self):
        self.env.close()
