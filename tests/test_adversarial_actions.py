"""Adversarial actions (issue 17): every DoF target flipping between its limits every
control step at full strength, on every bundled character, 32 simulations for 30 s.
No NaN or Inf reaches an observation or a reward; a simulation that diverges is reset
at once and its reward is 0 (never trained on). benchmarks/adversarial.py runs any
scale (the issue's: 1024 simulations for 10 minutes of simulated time)."""

from __future__ import annotations

import numpy as np
import pytest

from anima import characters, spec as spec_lib
from anima.env import Env

SIMS, SECONDS = 32, 30.0


def flipping_actions(env: Env, rng: np.random.Generator, steps: int):
    """Per step: each action slot at -1 or +1, every slot's sign flipped from the last
    step (strength slots stay at +1: full strength)."""
    sign = rng.choice([-1.0, 1.0], size=(env.nsim, env.action_dim)).astype(np.float32)
    strength = np.array([n.endswith("_strength") for n in env.static.actions.names])
    for _ in range(steps):
        sign = -sign
        yield np.where(strength, 1.0, sign).astype(np.float32)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(characters.BUNDLED))
def test_flipping_full_strength_actions_never_reach_the_learner_as_nan(name):
    spec = spec_lib.from_dict({
        "character": name,
        "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 1.0}],
        "termination": {"ground_contact": False, "head_below": None, "max_seconds": 10.0}})
    env = Env(spec, SIMS, seed=0)
    obs = env.reset()
    assert np.isfinite(obs).all()
    steps = int(SECONDS / env.ctrl_dt)
    for action in flipping_actions(env, np.random.default_rng(0), steps):
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        if info["diverged"].any():  # reset at once, and the row is not trained on
            assert truncated[info["diverged"]].all() and (reward[info["diverged"]] == 0).all()
