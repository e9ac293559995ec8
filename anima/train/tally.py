"""What happened between two reports: one accumulator for every collector.

A collector measures each control step with :func:`step_sums` (numpy on the
host, jax inside the device scan: the same function) and hands the runner one
:class:`EpisodeSums` per iteration; :class:`Tally` adds them up with the
learner's metrics and the timings until the next report (:func:`report_row`).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from anima import rewards


class EpisodeSums(NamedTuple):
    """Sums over control steps (and characters) of what the steps measured."""

    returns: object     # [] returns of the episodes that ended (not by divergence)
    lengths: object     # [] their lengths, in control steps
    episodes: object    # [] how many ended
    samples: object     # [] decisions
    terms: object       # [T] each reward term
    satisfied: object   # [T] decisions at which each term was satisfied
    errors: object      # [I] |target - current| of each real-time item
    diverged: object    # [] simulations that diverged (and were reset)

    def __add__(self, other: EpisodeSums) -> EpisodeSums:  # type: ignore[override]
        return EpisodeSums(*(a + b for a, b in zip(self, other)))


def step_sums(ep_return, ep_length, reward, terminated, truncated, diverged, *,
              terms, r_norm, errors):
    """One control step of B characters: (EpisodeSums, ep_return, ep_length).

    ``ep_return``/``ep_length`` float [B] are the running episodes', returned
    zeroed where an episode ended; reward and the masks are [B]; ``terms``,
    ``r_norm`` [B, T] and ``errors`` [B, I] as the step measured them
    (:class:`anima.env.StepOut`).
    """
    xp = jnp if isinstance(reward, jax.Array) else np
    done = terminated | truncated
    ep_return = ep_return + reward
    ep_length = ep_length + 1.0
    ended = (done & ~diverged).astype(np.float32)
    sums = EpisodeSums(
        returns=(ep_return * ended).sum(), lengths=(ep_length * ended).sum(),
        episodes=ended.sum(), samples=np.float32(reward.size),
        terms=terms.sum(0), satisfied=rewards.satisfied(r_norm).sum(0).astype(np.float32),
        errors=errors.sum(0), diverged=diverged.sum().astype(np.float32))
    return sums, xp.where(done, 0.0, ep_return), xp.where(done, 0.0, ep_length)


def no_sums(n_terms: int, n_items: int) -> EpisodeSums:
    zero = np.zeros(())
    return EpisodeSums(zero, zero, zero, zero, np.zeros(n_terms), np.zeros(n_terms),
                       np.zeros(n_items), zero)


class Tally:
    """The sums since the last report, checkpointed with the run (float64, numpy)."""

    def __init__(self, n_terms: int, n_items: int):
        self.n_terms, self.n_items = n_terms, n_items
        self.clear()

    def clear(self) -> None:
        self.sums = no_sums(self.n_terms, self.n_items)
        self.metrics_sum: dict[str, float] = {}
        self.updates = 0
        self.collect_s = self.learn_s = 0.0

    def add(self, sums: EpisodeSums, collect_s: float, metrics: dict, learn_s: float) -> None:
        """One iteration: what its collection measured, and its update's metrics."""
        host = jax.device_get(sums)
        self.sums = self.sums + EpisodeSums(*(np.asarray(x, np.float64) for x in host))
        for k, v in metrics.items():
            self.metrics_sum[k] = self.metrics_sum.get(k, 0.0) + float(v)
        self.updates += 1
        self.collect_s += collect_s
        self.learn_s += learn_s

    # the checkpoint's "stats" entry; its key names are those runs have always stored
    _KEYS = {"returns": "returns_sum", "lengths": "lengths_sum", "episodes": "episodes",
             "samples": "samples", "terms": "term_sum", "satisfied": "sat_sum",
             "errors": "err_sum"}

    def state(self) -> dict:
        d = {key: np.asarray(getattr(self.sums, f)) for f, key in self._KEYS.items()}
        return {**d, "metrics_sum": {k: np.asarray(v) for k, v in self.metrics_sum.items()},
                "updates": np.asarray(self.updates), "collect_s": np.asarray(self.collect_s),
                "learn_s": np.asarray(self.learn_s)}

    def load(self, d: dict) -> None:
        fields = {f: np.array(d[key], np.float64) for f, key in self._KEYS.items()}
        self.sums = EpisodeSums(**fields, diverged=np.zeros(()))
        self.metrics_sum = {k: float(np.asarray(v)) for k, v in d["metrics_sum"].items()}
        self.updates = int(np.asarray(d["updates"]))
        self.collect_s = float(np.asarray(d["collect_s"]))
        self.learn_s = float(np.asarray(d["learn_s"]))


def report_row(tally: Tally, names, step: int, lr: float, wall: float,
               diverged_resets: int, backend: str) -> dict:
    """The report's dict: ML-Agents' names and ours (docs/training.md lists them).
    ``names``: the collector's (term_names, item_labels)."""
    term_names, item_labels = names
    m = {k: v / max(tally.updates, 1) for k, v in tally.metrics_sum.items()}
    s = tally.sums
    n = max(float(s.samples), 1.0)
    episodes = float(s.episodes)
    seconds = tally.collect_s + tally.learn_s
    row = {
        "step": step, "wall_time": time.time(), "elapsed_s": wall,
        "Environment/Cumulative Reward": float(s.returns / episodes) if episodes else None,
        "Environment/Episode Length": float(s.lengths / episodes) if episodes else None,
        "Environment/Episodes": episodes,
        "Policy/Entropy": m.get("entropy"),
        "Policy/Learning Rate": lr,
        "Policy/Value Estimate": m.get("value_estimate"),
        "Losses/Policy Loss": m.get("policy_loss"),
        "Losses/Value Loss": m.get("value_loss"),
        "Losses/approx_kl": m.get("approx_kl"),
        "Losses/kl": m.get("kl"),
        "Losses/clipfrac": m.get("clipfrac"),
        "Losses/explained_variance": m.get("explained_variance"),
        "Losses/grad_norm": m.get("grad_norm"),
    }
    if "mirror_loss" in m:  # with a spec's mirror: on
        row["Losses/Mirror Loss"] = m["mirror_loss"]
    for i, name in enumerate(term_names):
        row[f"Rewards/{name}"] = float(s.terms[i] / n)
        row[f"Rewards/{name}/satisfied"] = float(s.satisfied[i] / n)
    for i, label in enumerate(item_labels):
        row[f"Tracking/{label}"] = float(s.errors[i] / n)
    row["Perf/steps_per_s"] = float(s.samples) / seconds if seconds > 0 else None
    row["Perf/collect_s"] = tally.collect_s
    row["Perf/learn_s"] = tally.learn_s
    row["Env/diverged_resets"] = diverged_resets
    row["backend"] = backend
    return row
