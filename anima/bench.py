"""``anima bench``: physics and environment throughput, measured in one run.

Figures are ratios taken in one run (this machine is shared and noisy): the
whole environment under random actions (PD targets and strengths written, the
batch stepped, then info values, targets, rewards, terminations, resets and
observations), and within the same steps the time spent stepping the physics
alone. ``env_overhead`` = physics-only time / env time at the same control
rate: 1.0 means the observation and reward code costs nothing.
"""

from __future__ import annotations

import os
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
    rng = np.random.default_rng(seed)
    lo, hi = env.layout.dof_range[:, 0], env.layout.dof_range[:, 1]
    pd = [rng.uniform(lo, hi, (nsim, lo.size)) for _ in range(8)]
    full = np.ones((nsim, len(env.layout.torque_limit)))
    actions = [rng.uniform(-1, 1, (nsim, env.action_dim)).astype(np.float32) for _ in range(8)]
    env.reset()
    k = [0]

    def physics_step():  # the raw batch alone: random PD targets, full strength
        k[0] += 1
        diverged = env.backend.step(pd[k[0] % 8], full)
        if diverged.any():
            env._reset_physics(np.flatnonzero(diverged))

    n, elapsed = _timed(physics_step, seconds / 2)
    raw_per_step = elapsed / n
    env.reset()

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
        "physics_steps_per_s": nsim * env.substeps / raw_per_step,
        "physics_in_env_steps_per_s": nsim * env.substeps / phys_per_step,
        "physics_decisions_per_s": nsim / phys_per_step,
        "env_steps_per_s": nsim / env_per_step,
        "env_overhead": phys_per_step / env_per_step,
    }


def run(nsims=(256, 1024), seconds: float = 3.0, spec_path: str | None = None) -> dict:
    """DESIGN §6's ``bench --json`` object; the largest nsim gives the top-level figures."""
    from anima import spec as spec_lib

    spec = spec_lib.load(Path(spec_path) if spec_path else DEFAULT_SPEC)
    rows = [measure(spec, n, seconds) for n in nsims]
    top = rows[-1]
    return {
        "cores": os.cpu_count(),
        "nsim": top["nsim"],
        "physics_steps_per_s": top["physics_steps_per_s"],
        "env_steps_per_s": top["env_steps_per_s"],
        "env_overhead": top["env_overhead"],
        "train_steps_per_s": {},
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
    return "\n".join(lines)
