"""How often a trained run falls when a real-time target jumps in mid-run, as a slider
dragged at once makes it do in the studio's Play tab and in an exported page.

Each of --sims simulations starts at the run's initial pose (no reset noise) with every
channel at its default (``anima.web_export.channel_defaults``, what a page holds before a
slider moves); simulation i jumps LABEL to VALUE at control step i * --stride and is
watched for --watch seconds after its jump. The same run held at VALUE from the start is
the baseline.

    .venv/bin/python benchmarks/target_jumps.py presets/velocity-run CoMVelX 2.0
        [--sims 64] [--stride 3] [--watch 5]

Prints the jump times followed by a fall, and the share of jumps that fell.
"""

from __future__ import annotations

import argparse

import numpy as np

from anima import policy as policy_lib
from anima import web_export
from anima.env import Env
from anima.evaluate import unlocked


def falls_after_jumps(run_dir: str, label: str, value: float, sims: int, stride: int,
                      watch_s: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Per simulation: its jump step and its falls within ``watch_s`` after it; and the
    control step's length (s)."""
    pol = policy_lib.load(run_dir)
    play = web_export.play_env(pol)
    defaults = dict(zip(play.channel_names, web_export.channel_defaults(play)))
    play.close()
    spec = unlocked(pol.spec)
    spec = spec.model_copy(update={"physics": spec.physics.model_copy(update={"reset_noise_deg": 0.0})})
    env = Env(spec, nsim=sims, seed=0)
    jump_at = np.arange(sims) * stride
    watch = round(watch_s / env.ctrl_dt)
    falls = np.zeros(sims, int)
    obs = env.reset(seed=0)
    for step in range(int(jump_at.max()) + watch):
        jumped = step >= jump_at
        env.hold_targets({**defaults, label: np.where(jumped, value, defaults[label]).astype(np.float32)})
        obs, _, terminated, _, _ = env.step(pol.act(obs))
        falls += terminated & jumped & (step < jump_at + watch)
    env.close()
    return jump_at, falls, env.ctrl_dt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("label")
    parser.add_argument("value", type=float)
    parser.add_argument("--sims", type=int, default=64)
    parser.add_argument("--stride", type=int, default=3, help="control steps between two simulations' jumps")
    parser.add_argument("--watch", type=float, default=5.0, help="seconds watched after each jump")
    args = parser.parse_args()
    jump_at, falls, dt = falls_after_jumps(args.run_dir, args.label, args.value, args.sims, args.stride, args.watch)
    fell = falls > 0
    print("jumps followed by a fall (s into the run):", " ".join(f"{k * dt:.3f}" for k in jump_at[fell]))
    print(f"{args.label} -> {args.value:g} in mid-run: {fell.sum()} of {args.sims} jumps "
          f"(over the first {jump_at.max() * dt:.2f} s) fell within {args.watch:g} s")


if __name__ == "__main__":
    main()
