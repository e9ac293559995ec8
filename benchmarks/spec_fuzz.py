"""How long the spec loader takes on broken specs: every preset mutated at random
(a value replaced, a key deleted, an unknown key added), N times each, timed one load
at a time, after the bundled characters and the label registry are loaded once.

    python benchmarks/spec_fuzz.py [--per-preset N] [--seed S]

Prints the slowest and the median load and how many loads were valid or refused
(docs/reliability.md quotes it). Any exception but a SpecError is a failure.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from anima import characters, spec as spec_lib  # noqa: E402

ODD_VALUES = [None, True, -1, 0, 1e999, float("nan"), "", "walker", "quadruped", [], {},
              [[[]]], {"label": "CoMVelX"}, "x" * 10_000, 10**30]


def paths(value, prefix=()):
    """Every path into a nested mapping/list (tests/test_spec_fuzz.py draws from it too)."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, prefix + (i,))


def mutate(doc, rng: random.Random):
    path = rng.choice([p for p in paths(doc) if p])
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    how = rng.choice(["replace", "delete", "add"])
    if how == "replace":
        parent[path[-1]] = rng.choice(ODD_VALUES)
    elif how == "delete":
        del parent[path[-1]]
    elif isinstance(parent, dict):
        parent[f"{path[-1]}_x"] = rng.choice(ODD_VALUES)
    else:
        parent.append(rng.choice(ODD_VALUES))
    return doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-preset", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    for name in characters.BUNDLED:
        characters.get(name)
    presets = sorted((ROOT / "presets").glob("*.yaml"))
    spec_lib.load(presets[0])
    times, valid, refused = [], 0, 0
    for preset in presets:
        for _ in range(args.per_preset):
            text = yaml.safe_dump(mutate(yaml.safe_load(preset.read_text()), rng))
            start = time.perf_counter()
            try:
                spec_lib.loads(text, base_dir=ROOT / "presets")
                valid += 1
            except spec_lib.SpecError:
                refused += 1
            times.append(time.perf_counter() - start)
    times.sort()
    print(f"{len(times)} loads ({valid} valid, {refused} refused in one line): "
          f"median {1e3 * times[len(times) // 2]:.1f} ms, slowest {1e3 * times[-1]:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
