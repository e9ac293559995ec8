"""Warnings: things a spec may say that load but probably do not do what the user
wants. Each is one line; ``anima check`` and the studio show them."""

from __future__ import annotations

from typing import TYPE_CHECKING

from anima.spec.errors import num

if TYPE_CHECKING:
    from anima.spec.models import RealtimeInfo, RealtimePosition, Spec

    Items = tuple[tuple[str, int, RealtimeInfo | RealtimePosition], ...]


def warnings(spec: Spec) -> tuple[str, ...]:
    """Every warning of ``spec``: rewards, then real-time items, poses, priorities."""
    items = spec.realtime_items()
    out = _rewards_on_steered_labels(spec, items)
    for n in range(len(items)):
        out += _item_warnings(spec, items, n)
    out += [f"poses.{name} replaces the {spec.character}'s built-in pose {name!r}"
            for name in spec.poses if name in spec.character_desc.poses]
    out += _size_warnings(spec, items)
    out += _perturbation_warnings(spec)
    out += _lock_fade_warnings(spec)
    terms = spec.reward_terms()
    if terms and all(t.priority == 0 for t in terms):
        out.append("rewards: every priority is 0, so the step reward is always 0")
    return tuple(out)


def _rewards_on_steered_labels(spec: Spec, items: Items) -> list[str]:
    return [f"rewards[{i}] ({reward.label}) acts on the label of {section}[{j}]: "
            f"the reward drives {reward.label} toward its tolerance while the "
            "real-time target steers it (the seed's §5.2.2 conflict)"
            for i, reward in enumerate(spec.rewards)
            for section, j, item in items if item.label == reward.label]


def _item_warnings(spec: Spec, items: Items, n: int) -> list[str]:
    """Warnings of the n-th real-time item (``items[n]``)."""
    section, i, item = items[n]
    where = f"{section}[{i}] ({item.label})"
    out = [f"{where} repeats the label of {other_section}[{j}]: two targets steer the same quantity"
           for other_section, j, other in items[:n] if other.label == item.label][:1]
    if "period_s" in item.model_fields_set and item.generation != "sweep":
        out.append(f"{where}: period_s is ignored unless generation is sweep")
    if "interval_s" in item.model_fields_set and item.generation != "random_during_episode":
        out.append(f"{where}: interval_s is ignored unless generation is random_during_episode")
    if item.generation == "random_during_episode":
        out += _drift(where, section, item)
        if item.interval_s >= spec.termination.max_seconds:
            out.append(f"{where}: interval_s {num(item.interval_s)} >= "
                       f"termination.max_seconds {num(spec.termination.max_seconds)}, "
                       "so the target never changes during an episode")
    return out


def _drift(where: str, section: str, item: RealtimeInfo | RealtimePosition) -> list[str]:
    """random_during_episode adds offsets in [min, max] to the target: offsets that
    never change sign (along some axis that counts) walk the target away forever."""
    lo, hi = item.min, item.max
    if section == "realtime_info":
        if lo > 0 or hi < 0:
            return [f"{where}: random_during_episode offsets in [{num(lo)}, {num(hi)}] "
                    "never change sign, so the target drifts without bound"]
        return []
    axes = range(2 if item.horizontal_only else 3)
    one_sided = [a for a in axes if lo[a] > 0 or hi[a] < 0]
    if not one_sided:
        return []
    a = one_sided[0]
    return [f"{where}: random_during_episode offsets in [{num(lo[a])}, {num(hi[a])}] "
            f"along {'xyz'[a]} never change sign, so the target drifts without bound"]


HEIGHT_MARGIN = 1.1  # a height target this far above the standing value is out of reach


def _size_warnings(spec: Spec, items: Items) -> list[str]:
    """Targets and tolerances written for another body: a height target above what
    the character's label reads standing (times HEIGHT_MARGIN), and a tolerance in
    metres larger than the character is tall."""
    from anima.characters.size import standing

    stature = standing(spec.character_desc)
    who = f"the {spec.character_desc.name}'s"
    out = []
    for section, i, item in items:
        stand = stature.labels.get(item.label)
        if section == "realtime_info" and "Height" in item.label and item.generation != \
                "random_during_episode" and stand is not None and item.max > stand * HEIGHT_MARGIN:
            out.append(f"{section}[{i}] ({item.label}): max {num(item.max)} m is above {who} "
                       f"standing {item.label} ({stand:.2f} m): a target it cannot reach")
    for where, term in _length_tolerances(spec, items):
        if term.tol_min > stature.height:
            out.append(f"{where}: tol_min {num(term.tol_min)} m is more than {who} height "
                       f"({stature.height:.2f} m): a tolerance for a bigger body?")
    return out


def _length_tolerances(spec: Spec, items: Items):
    """(where, tolerances) of every reward and error term on a label in metres."""
    from anima import labels

    for i, reward in enumerate(spec.rewards):
        if labels.get(reward.label).unit == "m":
            yield f"rewards[{i}] ({reward.label})", reward
    for section, i, item in items:
        if labels.get(item.label).unit == "m":
            yield f"{section}[{i}].error_reward ({item.label})", item.error_reward



def _lock_fade_warnings(spec: Spec) -> list[str]:
    """A fade that would not end within the run's training steps (the trainer then
    ends it at the start of the run's last iteration, so the run still ends unlocked)."""
    fade = spec.lock_fade
    if fade is None:
        return []
    from anima.ppo.learner import PRESETS

    steps = spec.training.steps or PRESETS[spec.training.preset]["steps"]
    if fade.end <= steps:
        return []
    return [f"lock_fade: end {fade.end:,} is after the run's {steps:,} training steps: "
            "anima train ends the fade by the start of its last iteration instead"]


def _perturbation_warnings(spec: Spec) -> list[str]:
    """Pushes that never come, do nothing or overlap; torque limits above the character's."""
    out = []
    push, rand = spec.perturbations.push, spec.perturbations.randomize
    if push is not None:
        where = "perturbations.push"
        if push.interval[0] >= spec.termination.max_seconds:
            out.append(f"{where}: interval {num(push.interval[0])} s >= termination.max_seconds "
                       f"{num(spec.termination.max_seconds)}, so no episode is ever pushed")
        if push.force[1] == 0:
            out.append(f"{where}: force is 0 N, so the pushes do nothing")
        if push.interval[0] < push.duration[1]:
            out.append(f"{where}: interval {num(push.interval[0])} s is shorter than duration "
                       f"{num(push.duration[1])} s: a new push replaces the one still held")
    if rand is not None and rand.motor_strength is not None and rand.motor_strength[1] > 1:
        out.append(f"perturbations.randomize.motor_strength: max {num(rand.motor_strength[1])} "
                   f"gives joints more torque than the {spec.character_desc.name}'s limits")
    return out
