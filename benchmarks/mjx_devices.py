"""MJX training throughput per device count: the same spec trained on 1, 2, ... devices.

    .venv/bin/python benchmarks/mjx_devices.py [SPEC] [--devices 1 2] [--iterations 6]

Each count trains SPEC (default tests/data/arms/spec.yaml, two arms on a ball; its
``training.envs`` split evenly over the devices) in a subprocess of its own, for
--iterations iterations, on the CPU with that many host devices forced
(``--xla_force_host_platform_device_count``: the CPU's cores are shared, so this
measures what splitting costs or gains, not more hardware), or with
``--platform gpu`` on the first N GPUs (``CUDA_VISIBLE_DEVICES``). The throughput is the
median of the runs' reported decisions per second after the first iteration (which
compiles). Prints one line per count and a JSON object (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = REPO / "tests" / "data" / "arms" / "spec.yaml"

TRAIN = """
import json, sys
import jax
from anima import spec as spec_lib, train
spec = spec_lib.load(sys.argv[1])
steps = int(sys.argv[3]) * spec.training.envs * spec.training.unroll
train.train(spec, sys.argv[2], steps=steps, backend="mjx",
            report_steps=spec.training.envs * spec.training.unroll, progress=lambda line: None)
print(json.dumps({"devices": len(jax.local_devices()), "platform": jax.devices()[0].platform}))
"""


def device_env(count: int, platform: str) -> dict[str, str]:
    """The environment that shows JAX ``count`` devices of ``platform``."""
    if platform == "cpu":
        return {**os.environ, "JAX_PLATFORMS": "cpu",
                "XLA_FLAGS": f"--xla_force_host_platform_device_count={count}"}
    return {**os.environ, "CUDA_VISIBLE_DEVICES": ",".join(map(str, range(count)))}


def measure(spec: Path, count: int, iterations: int, platform: str) -> dict:
    """One training on ``count`` devices: its devices and its steady decisions per second."""
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        res = subprocess.run([sys.executable, "-c", TRAIN, str(spec), str(run), str(iterations)],
                             env=device_env(count, platform), capture_output=True, text=True)
        if res.returncode != 0:
            raise SystemExit(f"{count} device(s): the training failed: {res.stderr.strip().splitlines()[-1]}")
        shown = json.loads(res.stdout.strip().splitlines()[-1])
        rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    rates = [r["Perf/steps_per_s"] for r in rows[1:]]
    return {**shown, "steps_per_s": statistics.median(rates), "compile_and_first_s": rows[0]["elapsed_s"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", nargs="?", default=str(DEFAULT_SPEC))
    parser.add_argument("--devices", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--platform", choices=["cpu", "gpu"], default="cpu")
    args = parser.parse_args()
    results = []
    for count in args.devices:
        r = measure(Path(args.spec), count, args.iterations, args.platform)
        results.append(r)
        ratio = r["steps_per_s"] / results[0]["steps_per_s"]
        print(f"{r['devices']} {r['platform']} device(s): {r['steps_per_s']:,.0f} decisions/s "
              f"({ratio:.2f}x the first), first iteration with compilation {r['compile_and_first_s']:.0f} s",
              flush=True)
    print(json.dumps({"spec": args.spec, "cores": os.cpu_count(), "results": results}, indent=1))


if __name__ == "__main__":
    main()
