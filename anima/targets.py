"""Target generation for real-time items (seed §4.4).

Targets live in *channels*: a real-time scalar is one channel, a real-time
position three (x, y, z). Each channel has a range [lo, hi] and a mode:

- ``random_at_episode_start``: drawn uniformly in [lo, hi] when an episode
  starts, then held;
- ``sweep``: a triangle wave through [lo, hi] with a random phase, covering
  the whole range within one ``period_s``;
- ``random_during_episode``: at the episode start and every ``interval_s``,
  a uniform offset drawn in [lo, hi] (relative) is added to the last target;
  the first is relative to the quantity's value at the start.

Everything here is pure array code over [B, C] arrays.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

MODES = ("random_at_episode_start", "sweep", "random_during_episode")
START, SWEEP, DURING = range(3)


@dataclasses.dataclass(frozen=True)
class TargetTable:
    """Per-channel constants, each [C]."""

    lo: np.ndarray              # float32
    hi: np.ndarray              # float32
    mode: np.ndarray            # int32, index into MODES
    period_steps: np.ndarray    # float32, sweep period in control steps
    interval_steps: np.ndarray  # int32, resampling interval in control steps (>= 1)

    @property
    def size(self) -> int:
        return len(self.lo)


def table(spec, ctrl_dt: float) -> TargetTable:
    """The channels of a spec's real-time items: realtime_info, then realtime_positions."""
    lo, hi, mode, period, interval = [], [], [], [], []

    def add(item, lo_, hi_):
        n = len(lo_)
        lo.extend(lo_)
        hi.extend(hi_)
        mode.extend([MODES.index(item.generation)] * n)
        period.extend([item.period_s / ctrl_dt] * n)
        interval.extend([max(1, round(item.interval_s / ctrl_dt))] * n)

    for item in spec.realtime_info:
        add(item, [item.min], [item.max])
    for item in spec.realtime_positions:
        add(item, list(item.min), list(item.max))
    return TargetTable(
        lo=np.array(lo, np.float32), hi=np.array(hi, np.float32),
        mode=np.array(mode, np.int32), period_steps=np.array(period, np.float32),
        interval_steps=np.array(interval, np.int32),
    )


def triangle(u):
    """Triangle wave of period 1: 0 at u = 0, 1 at u = 1/2."""
    return 1.0 - jnp.abs(2.0 * jnp.mod(u, 1.0) - 1.0)


def begin(key, tab: TargetTable, target, phase, current, starting):
    """New episodes' targets and sweep phases.

    Args:
      key: PRNG key.
      target, phase: float32 [B, C], the running targets and sweep phases.
      current: float32 [B, C], each channel's quantity now (for relative modes).
      starting: bool [B], the simulations whose episode starts now.
    Returns:
      (target, phase) with the starting rows renewed.
    """
    shape = target.shape
    k_draw, k_phase = jax.random.split(key)
    u = jax.random.uniform(k_draw, shape)
    draw = tab.lo + u * (tab.hi - tab.lo)
    new_phase = jax.random.uniform(k_phase, shape)
    swept = tab.lo + (tab.hi - tab.lo) * triangle(new_phase)
    fresh = jnp.select([tab.mode == START, tab.mode == SWEEP], [draw, swept], current + draw)
    rows = starting[:, None]
    return jnp.where(rows, fresh, target), jnp.where(rows, new_phase, phase)


def advance(key, tab: TargetTable, target, phase, t):
    """Targets after control step ``t`` (int32 [B], steps since the episode start, >= 1)."""
    swept = tab.lo + (tab.hi - tab.lo) * triangle(phase + t[:, None] / tab.period_steps)
    u = jax.random.uniform(key, target.shape)
    due = (t[:, None] % tab.interval_steps) == 0
    moved = jnp.where(due, target + tab.lo + u * (tab.hi - tab.lo), target)
    return jnp.select([tab.mode == SWEEP, tab.mode == DURING], [swept, moved], target)
