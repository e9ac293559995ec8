"""Conditional rewards (the seed's §4.5; DESIGN §3).

Each term maximizes or minimizes one quantity up to a tolerance, normalized to
[0, 1], squared and weighted by a priority::

    Δtol  = tol_max − tol_min
    maximize: Δinfo = clamp(info − tol_min, 0, Δtol)
    minimize: Δinfo = clamp(tol_max − info, 0, Δtol)
    r_norm = Δinfo / Δtol            ∈ [0, 1]
    term   = p · r_norm²

A term is *satisfied* when r_norm = 1: past its tolerance it stops competing
with the others, so an animator tunes tolerances rather than weights.
"""

from __future__ import annotations

from typing import Literal, Sequence

import jax.numpy as jnp
import numpy as np

Objective = Literal["maximize", "minimize"]


def normalized(value, objective: Objective, tol_min, tol_max):
    """r_norm ∈ [0, 1] of ``value`` (any array shape; tolerances broadcast)."""
    if objective not in ("maximize", "minimize"):
        raise ValueError(f"objective must be 'maximize' or 'minimize' (got {objective!r})")
    xp = jnp if _is_jax(value, tol_min, tol_max) else np
    tol_min, tol_max = xp.asarray(tol_min), xp.asarray(tol_max)
    delta_tol = tol_max - tol_min
    if xp is np and np.any(delta_tol <= 0):
        raise ValueError(f"tol_max must be greater than tol_min (got {tol_max} <= {tol_min})")
    if objective == "maximize":
        delta_info = xp.clip(xp.asarray(value) - tol_min, 0.0, delta_tol)
    else:
        delta_info = xp.clip(tol_max - xp.asarray(value), 0.0, delta_tol)
    return delta_info / delta_tol


def conditional(value, objective: Objective, tol_min, tol_max, priority):
    """The conditional reward term p · r_norm², elementwise over arrays.

    Args:
      value: the quantity (scalar or array; numpy or jax).
      objective: "maximize" (satisfied at value >= tol_max) or "minimize"
        (satisfied at value <= tol_min).
      tol_min, tol_max: the tolerance band, tol_min < tol_max.
      priority: the weight p in [0, 1].
    Returns:
      An array of value's shape with entries in [0, priority].
    """
    r = normalized(value, objective, tol_min, tol_max)
    return priority * r * r


def satisfied(r_norm, eps: float = 1e-6):
    """Whether a term is satisfied (r_norm = 1, up to rounding)."""
    return r_norm >= 1.0 - eps


def _is_jax(*xs) -> bool:
    import jax

    return any(isinstance(x, jax.Array) for x in xs)


def term_table(terms: Sequence) -> dict[str, np.ndarray]:
    """Per-term constants as arrays, for a vectorized evaluation of many terms.

    ``terms`` are ``anima.spec.RewardTerm``s. Returns sign (+1 maximize, -1
    minimize), tol_min, tol_max and priority, each float32 [T].
    """
    return {
        "maximize": np.array([t.objective == "maximize" for t in terms], bool),
        "tol_min": np.array([t.tol_min for t in terms], np.float32),
        "tol_max": np.array([t.tol_max for t in terms], np.float32),
        "priority": np.array([t.priority for t in terms], np.float32),
    }


def evaluate_terms(values, table: dict[str, np.ndarray]):
    """All terms at once: values float32 [B, T] -> (terms [B, T], r_norm [B, T])."""
    tol_min, tol_max = table["tol_min"], table["tol_max"]
    delta_tol = tol_max - tol_min
    delta_info = jnp.where(table["maximize"], values - tol_min, tol_max - values)
    r_norm = jnp.clip(delta_info, 0.0, delta_tol) / delta_tol
    return table["priority"] * r_norm * r_norm, r_norm
