"""Run directories for the tests: untrained policies (eval, play, export, render),
reading a trained run's report rows (resume tests), and MJX trainings that share their
compiled code."""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from anima import policy as policy_lib
from anima import spec as spec_lib
from anima import train
from anima.ppo import networks

ITEMS = """
realtime_info: [{label: CoMVelX, min: 0, max: 2}]
realtime_positions: [{label: LeftHand, min: [0.2, 0.1, 0.8], max: [0.5, 0.4, 1.4]}]
rewards: [{label: HeadHeightRelFeet, objective: maximize, tol_min: 0, tol_max: 1.5, priority: 0.4}]
"""
SYMMETRIC = ITEMS + "symmetry: {thighs: A, shins: A, feet: A, arms: S, forearms: S}\n"


def make_run(path, text=SYMMETRIC, hidden=(32, 32), seed=0, scramble=False):
    """An untrained run directory; ``scramble`` draws weights and normalizer statistics
    large enough that the actions span [-1, 1] (some clipped), as a trained policy's do."""
    pol = policy_lib.init(spec_lib.loads(text), hidden=hidden, seed=seed)
    if scramble:
        rng = np.random.default_rng(seed)

        def draw(x):
            x = np.asarray(x)
            scale = 1.0 / np.sqrt(x.shape[0]) if x.ndim == 2 else 0.2
            return jnp.asarray(rng.normal(0, scale, x.shape).astype(np.float32))

        pol.params = jax.tree_util.tree_map(draw, pol.params)
        o = pol.obs_dim
        pol.normalizer = networks.Normalizer(
            jnp.asarray(rng.normal(0, 0.5, o).astype(np.float32)),
            jnp.asarray(rng.uniform(0.05, 4.0, o).astype(np.float32)), jnp.array(1e4))
        pol.step = 4096
    policy_lib.save(path, pol)
    return path


def metrics_rows(run_dir) -> list[dict]:
    """The report rows of a run's metrics.jsonl."""
    return [json.loads(line) for line in (Path(run_dir) / "metrics.jsonl").read_text().splitlines()]


def deterministic(row: dict) -> dict:
    """A report row less its timings: what an exact resume must reproduce."""
    return {k: v for k, v in row.items()
            if not (k.startswith("Perf/") or k in ("wall_time", "elapsed_s"))}


def train_as_a_fresh_process(spec, run_dir, **kwargs):
    """``train.train`` after clearing JAX's trace caches, so that it lowers its functions
    as a fresh process does. JAX's persistent compilation cache keys compiled code by the
    lowered module, and the module numbers its private functions by what the process
    traced before (jax-ml/jax#38828): without the clearing, a second MJX training of the
    same spec and sizes in one process misses the cache and compiles its rollout again
    (over a minute on 2 cores)."""
    jax.clear_caches()
    return train.train(spec, run_dir, **kwargs)
