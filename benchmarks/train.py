"""Training throughput: end to end, env only, learner only, and the serial ceiling.

For each learner setting (the ``walker`` preset's 3×512 network and ``fast``),
measured in one process, one after the other:

- env only: decisions/s of ``Env.step`` under random actions, B characters;
- learner only: decisions/s of the jitted PPO update on a rollout of the run's
  shape (buffer / update time), after compilation;
- end to end: decisions/s of ``anima.train.train`` between its reports, the
  first (compilation) report left out: acting, stepping, bookkeeping, learning,
  logging and checkpointing, all of it;
- the ceiling 1 / (1/env + 1/learner): what a loop that loses no time between
  collecting and learning would reach, and end to end as a fraction of it.

A decision is one control step of one character. Usage::

    python benchmarks/train.py [--spec presets/velocity-run.yaml] [--iterations 4] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from anima import spec as spec_lib  # noqa: E402
from anima.bench import train_throughput  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(ROOT / "presets/velocity-run.yaml"))
    ap.add_argument("--presets", nargs="+", default=["walker", "fast"])
    ap.add_argument("--envs", type=int, default=None, help="characters (default: the preset's)")
    ap.add_argument("--iterations", type=int, default=3,
                    help="timed training iterations (at least 60,000 decisions)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    spec = spec_lib.load(args.spec)
    rows = [train_throughput(spec, p, args.envs, args.iterations) for p in args.presets]
    result = {"cores": os.cpu_count(), "spec": args.spec, "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"training throughput — {Path(args.spec).name}, {result['cores']} cores (decisions/s)")
    print(f"{'preset':>7} {'hidden':>14} {'envs':>5} {'buffer':>6} {'env':>8} {'learner':>8} "
          f"{'ceiling':>8} {'e2e':>8} {'e2e/ceil':>8} {'collect_s':>9} {'learn_s':>8} {'other_s':>8}")
    for r in rows:
        print(f"{r['preset']:>7} {'x'.join(map(str, r['hidden'])):>14} {r['envs']:>5} {r['buffer']:>6}"
              f" {r['env_decisions_per_s']:>8,.0f} {r['learner_decisions_per_s']:>8,.0f}"
              f" {r['ceiling_decisions_per_s']:>8,.0f} {r['end_to_end_decisions_per_s']:>8,.0f}"
              f" {r['fraction_of_ceiling']:>8.2f} {r['collect_s']:>9.2f} {r['learn_s']:>8.2f}"
              f" {r['other_s']:>8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
