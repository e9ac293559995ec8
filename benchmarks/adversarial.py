"""Adversarial actions at scale: every DoF target flipping between its limits each
control step at full strength, N simulations for S seconds of simulated time, on one
character; counts the non-finite observations and rewards (must be 0) and the
divergences (each reset at once).

    python benchmarks/adversarial.py [--character walker] [--sims 1024] [--seconds 600]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from anima import spec as spec_lib  # noqa: E402
from anima.env import Env  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--character", default="walker")
    ap.add_argument("--sims", type=int, default=1024)
    ap.add_argument("--seconds", type=float, default=600.0)
    args = ap.parse_args(argv)
    spec = spec_lib.from_dict({
        "character": args.character,
        "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 1.0}],
        "termination": {"ground_contact": False, "head_below": None, "max_seconds": 10.0}})
    env = Env(spec, args.sims, seed=0)
    obs = env.reset()
    bad_obs, bad_reward = int((~np.isfinite(obs)).sum()), 0
    rng = np.random.default_rng(0)
    sign = rng.choice([-1.0, 1.0], size=(env.nsim, env.action_dim)).astype(np.float32)
    strength = np.array([n.endswith("_strength") for n in env.static.actions.names])
    steps = int(args.seconds / env.ctrl_dt)
    start = time.perf_counter()
    for k in range(steps):
        sign = -sign
        obs, reward, *_ = env.step(np.where(strength, 1.0, sign).astype(np.float32))
        bad_obs += int((~np.isfinite(obs)).sum())
        bad_reward += int((~np.isfinite(reward)).sum())
        if k % 2000 == 0:
            print(f"step {k:,}/{steps:,}  diverged resets {env.diverged_resets}", flush=True)
    print(f"{args.character}: {args.sims} simulations x {args.seconds:g} s simulated "
          f"({steps * args.sims:,} control steps) in {time.perf_counter() - start:.0f} s: "
          f"{bad_obs} non-finite observation values, {bad_reward} non-finite rewards, "
          f"{env.diverged_resets} divergences reset")
    return 0 if bad_obs == 0 and bad_reward == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
