"""The terms of the step reward, derived from a spec: its manual rewards, then one auto
error term per real-time item. :mod:`anima.rewards` evaluates them."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Literal, Sequence

from anima.spec.errors import computed, fail

if TYPE_CHECKING:
    from anima.spec.models import RealtimeInfo, RealtimePosition, Spec

PRIORITY_SUM_TOL = 1e-9  # slack on "priorities sum to at most 1"


@dataclasses.dataclass(frozen=True)
class RewardTerm:
    """One term of the step reward, manual or the auto error term of a real-time item."""

    name: str  # unique: the label (manual; "#2", "#3" on repeats) or f"{label}Error" (auto)
    label: str
    objective: Literal["maximize", "minimize"]
    tol_min: float
    tol_max: float
    priority: float
    auto: bool
    source: tuple[Literal["realtime_info", "realtime_positions"], int] | None = None


def reward_terms(spec: Spec) -> tuple[RewardTerm, ...]:
    """Every term of the step reward: the manual rewards in order, named by their
    label, then one auto error term per real-time item, f"{label}Error"."""
    manual = [RewardTerm(name=r.label, label=r.label, objective=r.objective, tol_min=r.tol_min,
                         tol_max=r.tol_max, priority=r.priority, auto=False)
              for r in spec.rewards]
    auto = [_error_term(section, i, item) for section, i, item in spec.realtime_items()]
    return _numbered_repeats(manual + auto)


def _error_term(section: Literal["realtime_info", "realtime_positions"], index: int,
                item: RealtimeInfo | RealtimePosition) -> RewardTerm:
    """The auto term of a real-time item: minimize its tracking error."""
    e = item.error_reward
    return RewardTerm(name=f"{item.label}Error", label=item.label, objective="minimize",
                      tol_min=e.tol_min, tol_max=e.tol_max, priority=e.priority, auto=True,
                      source=(section, index))


def _numbered_repeats(terms: Sequence[RewardTerm]) -> tuple[RewardTerm, ...]:
    """The second and later terms of a name get "#2", "#3", ... appended."""
    seen: dict[str, int] = {}
    out = []
    for term in terms:
        seen[term.name] = seen.get(term.name, 0) + 1
        count = seen[term.name]
        out.append(term if count == 1 else dataclasses.replace(term, name=f"{term.name}#{count}"))
    return tuple(out)


def check_priorities(terms: Sequence[RewardTerm]) -> None:
    """There is something to learn, and the priorities sum to at most 1 (so is the reward)."""
    if not terms:
        raise fail("nothing to learn: add a reward or a real-time item", "rewards")
    total = math.fsum(t.priority for t in terms)
    if total > 1.0 + PRIORITY_SUM_TOL:
        raise fail(f"priorities sum to {computed(total)} (> 1), auto error terms included",
                   "rewards")
