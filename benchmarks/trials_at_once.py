"""How many trainings one machine should run at once (docs/benchmarks.md, "Trials at
once"): the decisions per second of one training alone, of one per core, and of one per
core each pinned to its own core (``taskset``), as ``anima sweep`` would run them.

    python benchmarks/trials_at_once.py [SPEC] [--steps N]

Each training is a fresh ``anima train SPEC --steps N`` in a temporary folder; its rate
is the mean of its reports' ``Perf/steps_per_s`` after the first (which holds the
compilation). Run it with nothing else running.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def steady_rate(run_dir: Path) -> float:
    rows = [json.loads(ln) for ln in (run_dir / "metrics.jsonl").read_text().splitlines()]
    rates = [r["Perf/steps_per_s"] for r in rows[1:]]
    return sum(rates) / len(rates)


def trainings_at_once(spec: str, steps: int, prefixes: list[list[str]], root: Path) -> list[float]:
    """Start one training per prefix (a command put before it, e.g. taskset), all at
    once; their steady rates."""
    runs = [root / f"run{i}" for i in range(len(prefixes))]
    procs = [subprocess.Popen([*prefix, sys.executable, "-m", "anima.cli", "train", spec,
                               "--run-dir", str(run), "--steps", str(steps)],
                              stdout=subprocess.DEVNULL, cwd=ROOT)
             for prefix, run in zip(prefixes, runs)]
    if any(p.wait() for p in procs):
        raise SystemExit("a training failed")
    return [steady_rate(run) for run in runs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", nargs="?", default="presets/velocity-run-mirror.yaml")
    parser.add_argument("--steps", type=int, default=122_880)
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    setups = {"one alone": [[]],
              f"{cores} at once": [[]] * cores,
              f"{cores} at once, each pinned to a core": [["taskset", "-c", str(c)]
                                                           for c in sorted(os.sched_getaffinity(0))]}
    print(f"{args.spec}, {args.steps:,} decisions per training, {cores} cores\n")
    print("| trainings | each (decisions/s) | together |\n| --- | ---: | ---: |")
    for name, prefixes in setups.items():
        with tempfile.TemporaryDirectory() as root:
            rates = trainings_at_once(args.spec, args.steps, prefixes, Path(root))
        each = ", ".join(f"{r:,.0f}" for r in rates)
        print(f"| {name} | {each} | {sum(rates):,.0f} |", flush=True)


if __name__ == "__main__":
    main()
