"""``anima bench``: physics and environment throughput, measured in one run.

Figures are ratios taken on the same machine at the same moment (this machine
is shared and noisy): raw physics (PD targets and strengths written, the
batch stepped) against the whole environment (that plus info values,
targets, rewards, terminations, observations and resets) at the same control
rate. ``env_overhead`` = physics-only time / env time: 1.0 means the
observation and reward code costs nothing.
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
    """Physics-only and env control steps of ``nsim`` characters, measured back to back."""
    from anima.env import Env

    env = Env(spec, nsim=nsim, seed=seed)
    rng = np.random.default_rng(seed)
    env.reset()
    lo, hi = env.static.dof_lo, env.static.dof_hi
    pd = [lo + rng.uniform(0, 1, (nsim, len(lo))) * (hi - lo) for _ in range(8)]
    strength = rng.uniform(0.5, 1.0, (nsim, env.spec.character_desc.n_joint))
    actions = [rng.uniform(-1, 1, (nsim, env.action_dim)).astype(np.float32) for _ in range(8)]
    k = {"p": 0, "e": 0}

    def physics():
        k["p"] += 1
        diverged = env.backend.step(pd[k["p"] % 8], strength)
        if diverged.any():
            env._reset_physics(np.flatnonzero(diverged))

    def env_step():
        k["e"] += 1
        env.step(actions[k["e"] % 8])

    # interleave the two so that both see the same machine load
    phys_n = phys_t = env_n = env_t = 0.0
    for _ in range(3):
        env.reset()
        n, t = _timed(physics, seconds / 3)
        phys_n, phys_t = phys_n + n, phys_t + t
        env.reset()
        n, t = _timed(env_step, seconds / 3)
        env_n, env_t = env_n + n, env_t + t
    phys_per_step, env_per_step = phys_t / phys_n, env_t / env_n
    return {
        "nsim": nsim,
        "substeps": env.substeps,
        "physics_steps_per_s": nsim * env.substeps / phys_per_step,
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
             f"{'nsim':>6} {'substeps':>8} {'physics steps/s':>16} {'env decisions/s':>16}"
             f" {'physics-only decisions/s':>25} {'env_overhead':>13}"]
    for r in result["by_nsim"]:
        lines.append(f"{r['nsim']:>6} {r['substeps']:>8} {r['physics_steps_per_s']:>16,.0f}"
                     f" {r['env_steps_per_s']:>16,.0f} {r['physics_decisions_per_s']:>25,.0f}"
                     f" {r['env_overhead']:>13.2f}")
    return "\n".join(lines)
