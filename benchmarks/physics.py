"""Raw physics throughput of the Walker in the CPU backend (mujoco.batch).

Random PD targets (uniform in each DoF's range, redrawn every control step),
full strength, flat scene, all cores. A "physics step" is one mj_step of one
simulation. Usage:

    python benchmarks/physics.py [--seconds S] [--nsim N ...] [--substeps K]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


if __package__ in (None, ""):  # run as a script from a checkout
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from anima.bench import raw_physics_steps_per_s  # noqa: E402
from anima import characters  # noqa: E402
WALKER = characters.get("walker")
from anima.physics.cpu import CpuBackend  # noqa: E402
from anima.physics.model import build  # noqa: E402


def physics_steps_per_s(nsim: int, seconds: float = 2.0, *, substeps: int = 4, nthread: int = 0,
                        persistent: bool = True, scene: str = "flat", seed: int = 0,
                        locks=None, character=WALKER) -> float:
    """Physics steps per second (simulations x substeps / wall time) of ``nsim``
    Walkers under random PD targets, measured for about ``seconds``."""
    model, layout = build(character, scene=scene, locks=locks)
    be = CpuBackend(model, layout, nsim, substeps, nthread=nthread, persistent=persistent)
    return raw_physics_steps_per_s(be, seconds, seed)


_ARMS = {"left_upper_arm", "left_forearm", "left_hand", "right_upper_arm", "right_forearm", "right_hand"}
# lock sets of the seed's chapter 5 experiments (their presets: docs/results.md)
LOCK_PRESETS = {
    "squat": {"head": ["rotation"], "chest": ["rotation"], "left_foot": ["translation"],
              "right_foot": ["translation"]},
    "balanced": {"spine": ["rotation"], "chest": ["rotation"], "head": ["rotation"]},
    "hands": {b: ["rotation", "translation"] for b in WALKER.bodies if b not in _ARMS},
}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--nsim", type=int, nargs="+", default=[256, 1024])
    p.add_argument("--substeps", type=int, default=4)
    p.add_argument("--nonpersistent", action="store_true", help="also time a non-persistent batch")
    p.add_argument("--locks", action="store_true", help="also time the seed's lock sets at the largest nsim")
    args = p.parse_args(argv)
    cores = os.cpu_count()
    print(f"Walker physics, flat scene, random PD targets, {cores} cores, "
          f"{args.substeps} substeps per control step")
    print(f"{'nsim':>6} {'batch':>12} {'physics steps/s':>16}")
    for nsim in args.nsim:
        modes = [True, False] if args.nonpersistent else [True]
        for persistent in modes:
            sps = physics_steps_per_s(nsim, args.seconds, substeps=args.substeps, persistent=persistent)
            print(f"{nsim:>6} {'persistent' if persistent else 'shared':>12} {sps:>16,.0f}")
    if args.locks:
        nsim = max(args.nsim)
        print(f"{'locks':>10} {'nsim':>6} {'physics steps/s':>16}")
        for name, locks in LOCK_PRESETS.items():
            sps = physics_steps_per_s(nsim, args.seconds, substeps=args.substeps, locks=locks)
            print(f"{name:>10} {nsim:>6} {sps:>16,.0f}")


if __name__ == "__main__":
    main()
