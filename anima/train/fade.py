"""Locks that fade out (the spec's ``lock_fade``): the locks' strength per iteration.

The runner asks :meth:`Fade.strength` for the strength of the iteration that starts
at a given decision count and sets it on the collector's physics
(``Backend.set_lock_strength``: 1 a full lock, 0 none); after the iteration it hands
:meth:`Fade.observe` the iteration's sums, which a performance-driven fade
(``when:``) reads to decide whether it begins. The schedule is a pure function of
the decision count and the step at which a triggered fade began (:attr:`Fade.began`,
checkpointed with the run), so a resumed run fades exactly as an uninterrupted one.

A fade whose ``end`` is after the run's last iteration (``--steps`` shorter than the
spec's, or the preset's steps) ends at the start of that iteration instead, so that
a run always finishes without locks: ``start``, ``end`` and ``over`` are clamped
there, said once on the console (and ``anima check`` warns of it).
"""

from __future__ import annotations

import numpy as np

STRENGTH_KEY = "Locks/strength"  # the report's column (metrics.jsonl, TensorBoard)
BEGAN_KEY = "Locks/fade_began"   # the decision count at which the fade began (None: not yet)


class Fade:
    """The schedule of ``cfg`` (a :class:`anima.spec.models.LockFade`) in a run whose
    last iteration starts at decision ``last_start``; ``term_names``: the run's reward
    terms, in the order of the collectors' sums."""

    def __init__(self, cfg, last_start: int, term_names=()):
        self.cfg = cfg
        self.end = min(int(cfg.end), max(int(last_start), 0))
        self.clamped = self.end < cfg.end
        self.start = min(int(cfg.start), self.end)
        self.when = cfg.when
        self.over = None if cfg.when is None else min(int(cfg.over), self.end - self.start)
        self.term = None if cfg.when is None else list(term_names).index(cfg.when.term)
        self.began: int | None = None  # a triggered fade: the decision count it began at

    def note(self) -> str | None:
        """One line when the run's length clamps the spec's schedule, else None."""
        if not self.clamped:
            return None
        return (f"lock_fade: end {self.cfg.end:,} is after this run's last iteration (step "
                f"{self.end:,}): the locks fade out by step {self.end:,} instead")

    def window(self) -> tuple[int, int]:
        """(a, b): strength 1 until decision a, 0 from b, linear in between. A triggered
        fade that has not begun yet begins at its deadline, ``end - over``."""
        if self.when is None:
            return self.start, self.end
        deadline = self.end - self.over
        a = deadline if self.began is None else min(max(self.began, self.start), deadline)
        return a, a + self.over

    def strength(self, step: int) -> float:
        """The locks' strength for the iteration that starts at decision ``step``."""
        a, b = self.window()
        if step >= b:
            return 0.0
        if step <= a:
            return 1.0
        return (b - step) / (b - a)

    def observe(self, step: int, sums) -> bool:
        """After the iteration that ended at decision ``step``, with its sums (an
        :class:`anima.train.tally.EpisodeSums`): a triggered fade begins now if the
        iteration satisfied its term often enough. True when it began."""
        if self.when is None or self.began is not None or step < self.start:
            return False
        satisfied = float(np.asarray(sums.satisfied)[self.term])
        samples = float(np.asarray(sums.samples))
        if samples > 0 and satisfied / samples >= self.when.satisfied:
            self.began = int(step)
            return True
        return False

    def state(self) -> dict:
        """The checkpoint's ``lock_fade`` entry."""
        return {"began": np.asarray(-1 if self.began is None else self.began, np.int64)}

    def load(self, d: dict | None) -> None:
        began = int(np.asarray((d or {}).get("began", -1)))
        self.began = None if began < 0 else began
