"""Conditional rewards (the seed's §4.5; README.md, "Conditional rewards").

Each term maximizes or minimizes one quantity up to a tolerance, normalized to
[0, 1], squared and weighted by a priority::

    Δtol  = tol_max − tol_min
    maximize: Δinfo = clamp(info − tol_min, 0, Δtol)
    minimize: Δinfo = clamp(tol_max − info, 0, Δtol)
    r_norm = Δinfo / Δtol            ∈ [0, 1]
    term   = p · r_norm²

A term is *satisfied* when r_norm = 1: past its tolerance it stops competing
with the others, so an animator tunes tolerances rather than weights.

:func:`evaluate_terms` is the one formula: the environment applies it to every
term of a spec at once (a table from :func:`term_table`); :func:`conditional`
and :func:`normalized` apply it to one term.
"""

from __future__ import annotations

from typing import Literal, Sequence

import jax
import jax.numpy as jnp
import numpy as np

Objective = Literal["maximize", "minimize"]

SATISFIED_EPS = 1e-6  # r_norm within this of 1 counts as satisfied (float32 rounding)


def term_table(terms: Sequence) -> dict[str, np.ndarray]:
    """Per-term constants as arrays, for a vectorized evaluation of many terms.

    ``terms`` are ``anima.spec.RewardTerm``s. Returns maximize (bool [T]: True to
    maximize, False to minimize) and tol_min, tol_max and priority (float32 [T]).
    """
    return {
        "maximize": np.array([t.objective == "maximize" for t in terms], bool),
        "tol_min": np.array([t.tol_min for t in terms], np.float32),
        "tol_max": np.array([t.tol_max for t in terms], np.float32),
        "priority": np.array([t.priority for t in terms], np.float32),
    }


def evaluate_terms(values, table: dict):
    """All terms at once: values [B, T] -> (terms [B, T], r_norm [B, T]).

    jax in (values or the table), jax out; all numpy, numpy out in the inputs'
    precision. The table's arrays broadcast against ``values`` along the last axis.
    """
    xp = jnp if _is_jax(values, *table.values()) else np
    tol_min, tol_max = table["tol_min"], table["tol_max"]
    delta_tol = tol_max - tol_min
    delta_info = xp.where(table["maximize"], values - tol_min, tol_max - values)
    r_norm = xp.clip(delta_info, 0.0, delta_tol) / delta_tol
    return table["priority"] * r_norm * r_norm, r_norm


def conditional(value, objective: Objective, tol_min, tol_max, priority):
    """The conditional reward term p · r_norm², elementwise over arrays.

    Args:
      value: the quantity (scalar or array; numpy or jax).
      objective: "maximize" (satisfied at value >= tol_max) or "minimize"
        (satisfied at value <= tol_min).
      tol_min, tol_max: the tolerance band, tol_min < tol_max.
      priority: the weight p in [0, 1].
    Returns:
      An array of value's shape with entries in [0, priority] (jax if any input is).
    """
    return _one_term(value, objective, tol_min, tol_max, priority)[0]


def normalized(value, objective: Objective, tol_min, tol_max):
    """r_norm ∈ [0, 1] of ``value`` (any array shape; tolerances broadcast)."""
    return _one_term(value, objective, tol_min, tol_max, 1.0)[1]


def satisfied(r_norm, eps: float = SATISFIED_EPS):
    """Whether a term is satisfied (r_norm = 1, up to rounding); numpy or jax arrays."""
    return r_norm >= 1.0 - eps


def _one_term(value, objective: Objective, tol_min, tol_max, priority):
    """(term, r_norm) of ``value`` by :func:`evaluate_terms` on a one-term table."""
    if objective not in ("maximize", "minimize"):
        raise ValueError(f"objective must be 'maximize' or 'minimize' (got {objective!r})")
    if not _is_jax(tol_min, tol_max) and np.any(np.asarray(tol_max) - np.asarray(tol_min) <= 0):
        raise ValueError(f"tol_max must be greater than tol_min "
                         f"(got {np.asarray(tol_max)} <= {np.asarray(tol_min)})")
    xp = jnp if _is_jax(value, tol_min, tol_max, priority) else np
    table = {"maximize": np.array([objective == "maximize"]), "tol_min": _column(xp, tol_min),
             "tol_max": _column(xp, tol_max), "priority": _column(xp, priority)}
    term, r_norm = evaluate_terms(_column(xp, value), table)
    # [()] makes a 0-d numpy result a numpy scalar, as numpy's own functions return
    return term[..., 0][()], r_norm[..., 0][()]


def _column(xp, x):
    """``x`` with a trailing term axis of size 1: [...] -> [..., 1]."""
    return xp.asarray(x)[..., None]


def _is_jax(*xs) -> bool:
    return any(isinstance(x, jax.Array) for x in xs)
