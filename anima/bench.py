"""``anima bench``: physics and environment throughput, measured in one run.

Figures are ratios taken in one run (this machine is shared and noisy): the
whole environment under random actions (PD targets and strengths written, the
batch stepped, then info values, targets, rewards, terminations, resets and
observations), and within the same steps the time spent stepping the physics
alone. ``env_overhead`` = physics-only time / env time at the same control
rate: 1.0 means the observation and reward code costs nothing.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_SPEC = Path(__file__).resolve().parent.parent / "presets" / "velocity-run.yaml"


def _timed(fn, seconds: float, warmup: int = 3) -> tuple[int, float]:
    for _ in range(warmup):
        fn()
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return n, elapsed


def raw_physics_steps_per_s(backend, seconds: float = 2.0, seed: int = 0) -> float:
    """Physics steps/s (simulations x substeps / wall time) of ``backend`` alone under
    random PD targets at full strength; diverged simulations reset, fallen ones left lying."""
    lay, nsim = backend.layout, backend.nsim
    rng = np.random.default_rng(seed)
    lo, hi = lay.dof_range[:, 0], lay.dof_range[:, 1]
    pool = [rng.uniform(lo, hi, (nsim, lo.size)) for _ in range(8)]  # drawing not timed
    full = np.ones((nsim, len(lay.torque_limit)))
    k = [0]

    def step():
        k[0] += 1
        diverged = backend.step(pool[k[0] % 8], full)
        if diverged.any():
            ids = np.flatnonzero(diverged)
            backend.reset(ids, np.broadcast_to(lay.qpos0, (ids.size, lay.nq)),
                          np.broadcast_to(lay.qvel0, (ids.size, lay.nv)))

    n, elapsed = _timed(step, seconds)
    return n * nsim * backend.substeps / elapsed


def measure(spec, nsim: int, seconds: float = 3.0, seed: int = 0) -> dict:
    """Raw physics, then env control steps of ``nsim`` characters under random actions.

    ``physics_steps_per_s`` is the raw batch alone (random PD targets, fallen
    characters left lying). ``env_overhead`` compares, within the env's own
    steps (the same states, contacts and resets), the time spent stepping the
    backend with the whole step, so the ratio does not depend on what else the
    machine is doing.
    """
    from anima.env import Env

    env = Env(spec, nsim=nsim, seed=seed)
    raw_rate = raw_physics_steps_per_s(env.backend, seconds / 2, seed)
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, (nsim, env.action_dim)).astype(np.float32) for _ in range(8)]
    env.reset()
    k = [0]

    def env_step():
        k[0] += 1
        env.step(actions[k[0] % 8])

    for _ in range(5):  # compile and warm up
        env_step()
    env.physics_seconds = 0.0
    n, elapsed = _timed(env_step, seconds, warmup=0)
    phys_per_step, env_per_step = env.physics_seconds / n, elapsed / n
    return {
        "nsim": nsim,
        "substeps": env.substeps,
        "physics_steps_per_s": raw_rate,
        "physics_in_env_steps_per_s": nsim * env.substeps / phys_per_step,
        "physics_decisions_per_s": nsim / phys_per_step,
        "env_steps_per_s": nsim / env_per_step,
        "env_overhead": phys_per_step / env_per_step,
    }


# -- training throughput ------------------------------------------------------


def learner_only(cfg, obs_dim: int, action_dim: int, repeats: int = 3) -> float:
    import jax

    from anima.ppo.learner import Learner, Rollout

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
    from anima import train

    iterations = max(iterations, -(-min_decisions // cfg.buffer_size))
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


def train_throughput(spec, preset: str, envs: int | None = None, iterations: int = 3,
                     env_seconds: float = 6.0) -> dict:
    """End to end, env only, learner only and the ceiling 1 / (1/env + 1/learner), decisions/s."""
    from anima.env import observation_size
    from anima.ppo.learner import resolve
    from anima.symmetry import layout

    training = spec.training.model_copy(update={"preset": preset})
    cfg = resolve(training, envs=envs)
    spec = spec.model_copy(update={"training": training})
    env_rate = measure(spec, cfg.envs, seconds=env_seconds)["env_steps_per_s"]
    action_dim = layout(spec.character_desc, spec.symmetry).dim
    learn_rate = learner_only(cfg, observation_size(spec), action_dim,
                              repeats=max(3, -(-60_000 // cfg.buffer_size)))
    e2e = end_to_end(spec, cfg, iterations)
    ceiling = 1.0 / (1.0 / env_rate + 1.0 / learn_rate)
    return {"preset": preset, "hidden": list(cfg.hidden), "envs": cfg.envs, "unroll": cfg.unroll,
            "buffer": cfg.buffer_size, "epochs": cfg.epochs, "batch_size": cfg.batch_size,
            "env_decisions_per_s": env_rate, "learner_decisions_per_s": learn_rate,
            "ceiling_decisions_per_s": ceiling, "end_to_end_decisions_per_s": e2e["decisions_per_s"],
            "fraction_of_ceiling": e2e["decisions_per_s"] / ceiling,
            "collect_s": e2e["collect_s"], "learn_s": e2e["learn_s"], "other_s": e2e["other_s"]}


def run(nsims=(256, 1024), seconds: float = 3.0, spec_path: str | None = None,
        presets=("walker", "fast")) -> dict:
    """The ``bench --json`` object (docs/benchmarks.md); the largest nsim gives the top-level figures,
    ``train_steps_per_s`` the end-to-end training decisions/s of each preset's network."""
    from anima import spec as spec_lib

    spec = spec_lib.load(Path(spec_path) if spec_path else DEFAULT_SPEC)
    rows = [measure(spec, n, seconds) for n in nsims]
    training = [train_throughput(spec, p) for p in presets]
    top = rows[-1]
    return {
        "cores": os.cpu_count(),
        "nsim": top["nsim"],
        "physics_steps_per_s": top["physics_steps_per_s"],
        "env_steps_per_s": top["env_steps_per_s"],
        "env_overhead": top["env_overhead"],
        "train_steps_per_s": {f"{t['preset']} {'x'.join(map(str, t['hidden']))}":
                              t["end_to_end_decisions_per_s"] for t in training},
        "training": training,
        "spec": str(spec_path or DEFAULT_SPEC.name),
        "by_nsim": rows,
    }


def format_table(result: dict) -> str:
    lines = [f"anima bench — {result['spec']}, {result['cores']} cores",
             f"{'nsim':>6} {'substeps':>8} {'raw physics steps/s':>20} {'in-env physics':>15}"
             f" {'env decisions/s':>16} {'env_overhead':>13}"]
    for r in result["by_nsim"]:
        lines.append(f"{r['nsim']:>6} {r['substeps']:>8} {r['physics_steps_per_s']:>20,.0f}"
                     f" {r['physics_in_env_steps_per_s']:>15,.0f} {r['env_steps_per_s']:>16,.0f}"
                     f" {r['env_overhead']:>13.2f}")
    if result.get("training"):
        lines.append(f"training (decisions/s) {'hidden':>14} {'envs':>5} {'env':>8} {'learner':>8}"
                     f" {'ceiling':>8} {'e2e':>8} {'e2e/ceil':>8}")
        for t in result["training"]:
            lines.append(f"{t['preset']:>22} {'x'.join(map(str, t['hidden'])):>14} {t['envs']:>5}"
                         f" {t['env_decisions_per_s']:>8,.0f} {t['learner_decisions_per_s']:>8,.0f}"
                         f" {t['ceiling_decisions_per_s']:>8,.0f}"
                         f" {t['end_to_end_decisions_per_s']:>8,.0f} {t['fraction_of_ceiling']:>8.2f}")
    return "\n".join(lines)
