"""``make demo`` until training lands: characters of a bundled preset holding
their initial pose under PD control, with the metrics ``anima eval`` will report."""

from __future__ import annotations

import json
import sys

import numpy as np


def main(argv: list[str]) -> int:
    from anima import rollout, spec as spec_lib
    from anima.env import Env

    path = argv[0] if argv else "presets/velocity-run.yaml"
    try:
        spec = spec_lib.load(path)
    except spec_lib.SpecError as err:
        print(f"error: {path}: {err}", file=sys.stderr)
        return 2
    env = Env(spec, nsim=64, seed=0)
    hold = rollout.hold_pose_action(env)
    print(f"{path}: {env.nsim} characters, obs {env.obs_dim}, actions {env.action_dim}"
          f" (full {env.full_action_dim}); holding the initial pose for 5 s")
    metrics = rollout.run(env, lambda obs: np.broadcast_to(hold, (len(obs), len(hold))),
                          seconds=5.0, progress=lambda s: print("  " + s, flush=True))
    print(json.dumps(metrics, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
