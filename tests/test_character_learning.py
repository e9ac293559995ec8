"""Every new bundled character learns: a short centre-of-mass height tracking task
(the root's rotation locked, so the legs alone move the body up and down) trained
for a small budget cuts the tracking error of the untrained policy by 40% or more.
A character whose descriptor, actuators or observations broke would not."""

from __future__ import annotations

import numpy as np
import pytest

from anima import characters, episodes, policy, spec as spec_lib, train
from anima.characters.size import standing
from anima.env import Env

STEPS = 50_000


def tracking_spec(name: str):
    char = characters.get(name)
    com = standing(char).labels["CoMHeight"]
    return spec_lib.from_dict({
        "character": name,
        "realtime_info": [{
            "label": "CoMHeight", "min": round(0.6 * com, 3), "max": round(0.95 * com, 3),
            "generation": "random_at_episode_start",
            "error_reward": {"tol_min": 0.0, "tol_max": round(0.5 * com, 3), "priority": 0.5}}],
        "locks": {char.root: ["rotation"]},
        "termination": {"head_below": None, "ground_contact": False, "max_seconds": 2.0},
        # a short-horizon task: gamma 0.95 and a fixed step size, as the reaching test
        "training": {"preset": "fast", "gamma": 0.95, "kl_target": 0.0, "envs": 32,
                     "unroll": 16, "batch_size": 128, "hidden": [64, 64]},
    })


@pytest.mark.slow
@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_a_short_training_cuts_the_tracking_error(tmp_path, name):
    spec = tracking_spec(name)
    out = train.train(spec, tmp_path / "run", steps=STEPS, progress=lambda line: None)

    def mae(pol):
        result = episodes.run(Env(spec, 16, seed=123), pol.act, seconds=2.0)
        return np.mean([t["mae"] for t in result["tracking"].values()])

    untrained = mae(policy.init(spec, out["config"].hidden, seed=0))
    trained = mae(policy.load(tmp_path / "run"))
    assert trained <= 0.6 * untrained, (trained, untrained)
