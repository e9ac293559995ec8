"""The learning-rate schedule: linear decay over the run, optionally adapted to a KL
target after each iteration (RSL-RL's adaptive schedule), and where it resumes.

The step size of an iteration at ``step`` decisions is
``learning_rate * scale * (1 - step / steps)``; the functions here move ``scale``.
"""

from __future__ import annotations

import math

from anima.ppo.learner import Config

LR_MIN, LR_MAX = 1e-5, 1e-2  # the adaptive schedule's bounds


def learning_rate(cfg: Config, scale: float, step: int) -> float:
    """The step size of the iteration that starts at ``step`` decisions."""
    return cfg.learning_rate * scale * max(0.0, 1.0 - step / cfg.steps)


def adapt_lr_scale(cfg: Config, scale: float, kl: float) -> float:
    """The learning-rate factor after an iteration whose KL was ``kl`` (cfg.kl_target)."""
    if cfg.kl_target <= 0 or not math.isfinite(kl):
        return scale
    if kl > 2.0 * cfg.kl_target:
        scale /= 1.5
    elif kl < 0.5 * cfg.kl_target:
        scale *= 1.5
    return _bounded_scale(cfg, scale)


def _bounded_scale(cfg: Config, scale: float) -> float:
    """``scale`` within the adaptive schedule's step-size bounds [LR_MIN, LR_MAX]."""
    return min(max(scale, LR_MIN / cfg.learning_rate), LR_MAX / cfg.learning_rate)


def resumed_lr_scale(cfg: Config, scale: float, step: int, trained_steps: int) -> float:
    """The learning-rate factor a resumed run starts from.

    Resumed with the same ``steps``, the checkpoint's factor goes on unchanged (an
    exact resume). A run extended to more steps recomputes the linear decay over the
    new total, which, for the fixed schedule, is ML-Agents' rule. With the adaptive
    schedule (``kl_target``), the factor had grown to make up for the decay and hits
    its ceiling as the decay reaches 0 at the end of a run, so recomputing the decay
    alone would jump the step size up to a hundred times what it was, and the first
    updates would undo what the run had learned. Instead the step size the run ended
    with is kept, within the schedule's bounds, and the adaptation takes it from there.
    """
    if cfg.kl_target <= 0 or trained_steps == cfg.steps:
        return scale
    ended = cfg.learning_rate * scale * max(0.0, 1.0 - step / trained_steps)
    decay = 1.0 - step / cfg.steps
    if decay <= 0:  # nothing left to train
        return scale
    return _bounded_scale(cfg, ended / (cfg.learning_rate * decay))
