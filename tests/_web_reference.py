"""What a web export's page must show: the run played in Python, as the page plays it.

The browser parity test compares the page's obs, actions and qpos, control step by
control step, with :func:`reference`'s.
"""

import numpy as np

from anima import policy as policy_lib
from anima import web_export
from anima.env import Env, controls
from anima.evaluate import unlocked


def held_targets(channels, defaults, holds: dict) -> dict[str, float]:
    """Every channel held: at its default (the manifest's ``channel_defaults``), or at
    ``holds``' value (a channel name -> a number, or a position label -> [x, y, z])."""
    out = dict(zip(channels, defaults))
    for name, value in holds.items():
        if isinstance(value, (list, tuple)):
            out.update({f"{name}.{c}": float(v) for c, v in zip("xyz", value)})
        else:
            out[name] = float(value)
    return out


def reference(run_dir, seconds: float, holds: dict) -> dict:
    """The run's policy played for ``seconds`` as the web page plays it.

    State: the physics starts at the manifest's ``init`` (``qpos`` and ``qvel``: the
    model's keyframe ``init``, the spec's initial pose exactly, no reset noise); every
    real-time channel is held at its target from the start (:func:`held_targets`:
    ``channel_defaults`` with ``holds`` over them), so no target moves; the policy acts
    deterministically; no pushes, no randomization. A fall or the episode length
    (``max_steps``) resets to the same initial state, as the page does.

    Returns float arrays over the control steps k = 0 .. round(seconds / ctrl_dt) - 1:
    ``obs`` [K, obs_dim] and ``actions`` [K, NA] (the step graph's outputs at the state
    of step k), ``qpos`` [K, nq] (that state), and ``t`` [K] (its time in the episode).
    """
    pol = policy_lib.load(run_dir)
    play = web_export.play_env(pol)
    holds = held_targets(play.channel_names, web_export.channel_defaults(play), holds)
    play.close()
    spec = unlocked(pol.spec)
    spec = spec.model_copy(update={"physics": spec.physics.model_copy(update={"reset_noise_deg": 0.0})})
    env = Env(spec, nsim=1, seed=0)
    env.hold_targets(holds)
    obs = env.reset(seed=0)
    rows = {"obs": [], "actions": [], "qpos": [], "t": []}
    t = 0.0
    for _ in range(round(seconds / env.ctrl_dt)):
        action = pol.act(obs)
        rows["obs"].append(obs[0])
        rows["actions"].append(controls(env.static, action)[0][0])
        rows["qpos"].append(np.array(env.backend.raw().qpos[0]))
        rows["t"].append(t)
        obs, _, terminated, truncated, _ = env.step(action)
        t = 0.0 if terminated[0] or truncated[0] else t + env.ctrl_dt
    env.close()
    return {k: np.asarray(v) for k, v in rows.items()}
