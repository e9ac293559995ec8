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
import tempfile
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script from a checkout
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import jax  # noqa: E402

from anima import spec as spec_lib  # noqa: E402
from anima import train  # noqa: E402
from anima.env import Env  # noqa: E402
from anima.ppo.learner import Learner, Rollout, resolve  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def env_only(spec, envs: int, steps: int, seed: int = 0) -> float:
    env = Env(spec, envs, seed=seed)
    env.reset()
    rng = np.random.default_rng(seed)
    actions = [rng.normal(0, 0.6, (envs, env.action_dim)).astype(np.float32) for _ in range(8)]
    for k in range(5):
        env.step(actions[k % 8])
    start = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 8])
    return envs * steps / (time.perf_counter() - start)


def learner_only(cfg, obs_dim: int, action_dim: int, repeats: int = 3) -> float:
    lrn = Learner(cfg, obs_dim, action_dim)
    state = lrn.init(0)
    rng = np.random.default_rng(0)
    T, B = cfg.unroll, cfg.envs
    f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    data = Rollout(obs=f(T, B, obs_dim), last_obs=f(B, obs_dim), action=f(T, B, action_dim),
                   logp=f(T, B), reward=rng.uniform(size=(T, B)).astype(np.float32),
                   terminated=np.zeros((T, B), np.float32), truncated=np.zeros((T, B), np.float32),
                   diverged=np.zeros((T, B), np.float32), boot_value=np.zeros((T, B), np.float32))
    for _ in range(2):  # compile, warm up
        state, m = lrn.update(state, data, np.float32(1e-4))
        jax.block_until_ready(m)
    start = time.perf_counter()
    for _ in range(repeats):
        state, m = lrn.update(state, data, np.float32(1e-4))
        jax.block_until_ready(m)
    return cfg.buffer_size * repeats / (time.perf_counter() - start)


def end_to_end(spec, cfg, iterations: int, min_decisions: int = 60_000) -> dict:
    iterations = max(iterations, -(-min_decisions // cfg.buffer_size))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        train.train(spec, Path(tmp) / "run", steps=cfg.buffer_size * (iterations + 1),
                    envs=cfg.envs, report_steps=cfg.buffer_size, checkpoint_steps=10**12,
                    progress=lambda line: None)
        rows = [json.loads(x) for x in (Path(tmp) / "run" / "metrics.jsonl").read_text().splitlines()]
    first, last = rows[0], rows[-1]  # the first report holds the compilation
    seconds = last["elapsed_s"] - first["elapsed_s"]
    collect = sum(r["Perf/collect_s"] for r in rows[1:])
    learn = sum(r["Perf/learn_s"] for r in rows[1:])
    return {"decisions_per_s": (last["step"] - first["step"]) / seconds,
            "collect_s": collect, "learn_s": learn, "other_s": seconds - collect - learn}


def measure(spec, preset: str, envs: int | None, iterations: int) -> dict:
    training = spec.training.model_copy(update={"preset": preset})
    cfg = resolve(training, envs=envs)
    spec = spec.model_copy(update={"training": training})
    env_rate = env_only(spec, cfg.envs, max(40, -(-60_000 // cfg.envs)))
    probe = Env(spec, 1)
    learn_rate = learner_only(cfg, probe.obs_dim, probe.action_dim,
                              repeats=max(3, -(-60_000 // cfg.buffer_size)))
    e2e = end_to_end(spec, cfg, iterations)
    ceiling = 1.0 / (1.0 / env_rate + 1.0 / learn_rate)
    return {"preset": preset, "hidden": list(cfg.hidden), "envs": cfg.envs, "unroll": cfg.unroll,
            "buffer": cfg.buffer_size, "epochs": cfg.epochs, "batch_size": cfg.batch_size,
            "env_decisions_per_s": env_rate, "learner_decisions_per_s": learn_rate,
            "ceiling_decisions_per_s": ceiling, "end_to_end_decisions_per_s": e2e["decisions_per_s"],
            "fraction_of_ceiling": e2e["decisions_per_s"] / ceiling,
            "collect_s": e2e["collect_s"], "learn_s": e2e["learn_s"], "other_s": e2e["other_s"]}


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
    rows = [measure(spec, p, args.envs, args.iterations) for p in args.presets]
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
