"""A trained policy, loaded from a run directory (docs/training.md describes one).

A run directory holds ``spec.yaml`` (the snapshot trained on) and
``checkpoints/``. The checkpoint keys a policy needs (the learner writes more)::

    {"step": int, "config": {"hidden": int32 [L]},
     "params": {"policy": ..., "value": ..., "log_std": [A]},
     "normalizer": {"mean": [O], "var": [O], "count": []}}
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from anima import spec as spec_lib
from anima.errors import UsageError
from anima.env import observation_size
from anima.ppo import checkpoint, networks
from anima.symmetry import layout as action_layout


class RunError(UsageError):
    """A run directory that cannot be used: a user mistake, reported in one line."""


@dataclasses.dataclass
class Policy:
    spec: spec_lib.Spec
    params: dict
    normalizer: networks.Normalizer
    hidden: tuple[int, ...]
    step: int

    def __post_init__(self):
        self.obs_dim = observation_size(self.spec)
        self.actions = action_layout(self.spec.character_desc, self.spec.symmetry)
        self.action_dim = self.actions.dim
        _, policy_apply, _ = networks.make(self.obs_dim, self.action_dim, self.hidden)
        self.policy_apply = policy_apply
        self._act = jax.jit(lambda p, n, o: networks.deterministic_action(policy_apply, p, n, o))

    def act(self, obs) -> np.ndarray:
        """Deterministic actions [B, A] for observations [B, O]."""
        return np.asarray(self._act(self.params, self.normalizer, jnp.asarray(obs, jnp.float32)))


def init(spec, hidden=(512, 512, 512), seed: int = 0) -> Policy:
    """An untrained policy for ``spec`` (a baseline, and the learner's start)."""
    obs_dim = observation_size(spec)
    act_dim = action_layout(spec.character_desc, spec.symmetry).dim
    init_fn, _, _ = networks.make(obs_dim, act_dim, hidden)
    return Policy(spec, init_fn(jax.random.PRNGKey(seed)), networks.normalizer_init(obs_dim),
                  tuple(hidden), 0)


def load(run_dir) -> Policy:
    """The policy of the newest valid checkpoint of ``run_dir`` (a run or a preset dir)."""
    run_dir = Path(run_dir)
    spec_path = run_dir / "spec.yaml"
    if not spec_path.is_file():
        raise RunError(f"{run_dir}: not a run directory (no spec.yaml)")
    try:
        spec = spec_lib.load(spec_path)
    except spec_lib.SpecError as err:
        raise RunError(f"{spec_path}: {err}") from None
    try:
        step, state = checkpoint.load_latest(run_dir / "checkpoints")
    except checkpoint.CheckpointError as err:
        raise RunError(str(err)) from None
    hidden = tuple(int(h) for h in np.asarray(state["config"]["hidden"]))
    template = init(spec, hidden)
    params = checkpoint.restore(template.params, state["params"])
    norm = state["normalizer"]
    normalizer = networks.Normalizer(jnp.asarray(norm["mean"]), jnp.asarray(norm["var"]),
                                     jnp.asarray(norm["count"]))
    return Policy(spec, params, normalizer, hidden, int(step))


def save(run_dir, pol: Policy, extra: dict | None = None, keep: int = 3) -> Path:
    """Write ``pol`` (plus the learner's ``extra`` keys) as a checkpoint of ``run_dir``."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    spec_file = run_dir / "spec.yaml"
    if not spec_file.exists():
        text = spec_lib.dump(spec_lib.relocated(pol.spec, run_dir))
        checkpoint.write_atomic(spec_file, text.encode())
    tree = {"step": pol.step, "config": {"hidden": np.asarray(pol.hidden, np.int32)},
            "params": pol.params,
            "normalizer": {"mean": pol.normalizer.mean, "var": pol.normalizer.var,
                           "count": pol.normalizer.count}}
    tree.update(extra or {})
    return checkpoint.save(run_dir / "checkpoints", pol.step, tree, keep=keep)
