"""Episode metrics beyond the rewards: gait phase, stairs climbed, doors passed.

They are computed by ``anima eval`` from traces of registry labels recorded at
every control step (``Env(record=...)``), cut into episodes. Each function
takes one episode's trace after the settling time and returns plain numbers;
:func:`summarize` aggregates them over every episode of an evaluation.

- **contact correlation**: Pearson correlation of the left and right foot's
  ground contact (``LeftFootContact``, ``RightFootContact``, 0 or 1 per step) over
  the episode. Alternating feet (a biped run) read near −1, both feet together
  (a kangaroo hop) near +1. Episodes where a foot never changes state have no
  correlation and are left out (``gait_episodes`` counts the rest).
- **lead consistency**: each touchdown (contact 0 → 1) of the left foot is paired
  with the right foot's nearest touchdown if it is less than half a stride (the
  median interval of left touchdowns) and half a second away; the pair's leading
  foot is the one that lands first (same step: no lead). Consistency is
  ``|left-first − right-first| / pairs`` over all pairs: 1 when the same foot
  always leads (a gallop), near 0 when the lead alternates or the feet land
  together. ``leading_foot`` names the majority.
- **phase offset**: for each stride of the left foot (one touchdown to the next)
  holding exactly one right touchdown, where in the stride that touchdown falls,
  folded to 0..0.5 and averaged: 0.5 when the feet land half a stride apart (a walk
  or run), 0 when together (a hop), in between for a skip or gallop. Unlike the
  correlation it does not depend on how long both feet are in the air: a perfectly
  alternating run with 59% flight and no double support has a correlation of only
  −0.26, and a phase offset of 0.5.
- **flight fraction**: the share of steps with neither foot on the ground.
- **step asymmetry**: a foot's step runs from the other foot's touchdown to its own
  (two touchdowns of one foot in a row are no step; a touchdown after less than
  :data:`MIN_AIR_S` in the air is the same contact flickering); its time, and its length: the
  distance from the other foot to it at its touchdown, along the episode's direction
  of travel (the feet's midpoint from the first settled step to the last; length is
  left out of episodes that travel under :data:`MIN_TRAVEL_M`). The asymmetry of
  each is ``|left mean − right mean| / (mean of the two)`` over every step of the
  evaluation: 0 for a symmetric gait, 0.2 when one side's steps are 20% longer.
- **many feet** (a character whose feet have no left/right roles, as a quadruped):
  the contact correlation of every pair of the bodies allowed to touch the ground
  (``contact:<body>`` records), the flight fraction (no foot down) and a footfall
  line per foot. A trot reads positive on the diagonal pairs and negative on the
  lateral ones; a bound positive on the front pair and on the hind pair.
- **footfalls**: a gait diagram of the longest episode's first
  :data:`FOOTFALL_S` settled seconds, one mark per control step and foot
  (``#`` on the ground, ``.`` in the air), so a run, a skip and a hop can be told
  apart by eye.
- **means**: the mean of each of :data:`MEAN_LABELS` over the settled steps (arm
  angular speed for the antisymmetry claim, whole-body angular speed, forward
  speed, torso uprightness).
- **steps climbed** (stairs): the highest step whose top the lower foot reached,
  measured as the rise of the lower foot above its height at the episode's
  start in units of the step height, rounded, from 0 to the number of steps.
- **openings passed** (doors): walls whose far face the pelvis crossed while
  inside the walls' extent along y (walls are solid: crossing them means going
  through the opening).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

GAIT_LABELS = ("LeftFootContact", "RightFootContact")
# scalars whose mean over the settled steps eval reports under "means" (the seed's
# claims: antisymmetry calms the arms, locks steady the run)
MEAN_LABELS = ("ArmAngVelSumMag", "AngVelSumMag", "CoMVelX", "TorsoUpright", "HeadHeightRelFeet")
PAIR_WINDOW_S = 0.5
MIN_TRAVEL_M = 0.5
MIN_AIR_S = 0.05
FOOTFALL_S = 3.0


def footfall_marks(contact: np.ndarray) -> str:
    """A 0/1 contact series as a gait-diagram line: ``#`` on the ground, ``.`` in the air."""
    return "".join("#" if c > 0.5 else "." for c in np.asarray(contact))


def foot_records(spec) -> tuple[str, ...]:
    """The records whose contacts make the gait: the feet by role (a biped), else every
    body allowed to touch the ground (``contact:<body>``, a quadruped's four feet)."""
    from anima import labels

    char = spec.character_desc
    if {"left_foot", "right_foot"} <= set(char.roles):
        return GAIT_LABELS
    return tuple(labels.contact_record(b) for b in char.bodies if b in char.ground_ok)


def mean_labels(spec) -> tuple[str, ...]:
    """The :data:`MEAN_LABELS` whose roles ``spec``'s character has."""
    from anima import labels

    roles = set(spec.character_desc.roles)
    return tuple(n for n in MEAN_LABELS if set(labels.get(n).roles) <= roles)


def gait_labels(spec) -> tuple[str, ...]:
    """The records :func:`episode_metrics` needs for ``spec``'s character and scene."""
    names = list(foot_records(spec)) + list(mean_labels(spec))
    if names[:2] == list(GAIT_LABELS) or spec.scene.type == "stairs":
        names += ["LeftFoot", "RightFoot"]
    if spec.scene.type == "doors":
        names += ["Pelvis"]
    return tuple(names)


def contact_correlation(left: np.ndarray, right: np.ndarray) -> float:
    """Pearson correlation of two 0/1 contact series; nan when either is constant."""
    left, right = np.asarray(left, float), np.asarray(right, float)
    if len(left) < 2 or left.std() == 0 or right.std() == 0:
        return float("nan")
    return float(np.corrcoef(left, right)[0, 1])


def touchdowns(contact: np.ndarray) -> np.ndarray:
    """Step indices where a 0/1 contact series goes from 0 to 1."""
    c = np.asarray(contact) > 0.5
    return np.flatnonzero(~c[:-1] & c[1:]) + 1


def landings(contact: np.ndarray, min_air_steps: int) -> np.ndarray:
    """Touchdowns that follow at least ``min_air_steps`` steps in the air."""
    c = np.asarray(contact) > 0.5
    lifted = np.flatnonzero(c[:-1] & ~c[1:]) + 1  # first step in the air
    out = []
    for t in touchdowns(contact):
        before = lifted[lifted < t]
        if len(before) and t - before[-1] >= min_air_steps:
            out.append(t)
    return np.array(out, int)


def lead_counts(left: np.ndarray, right: np.ndarray, window: int) -> tuple[int, int]:
    """(left-first, right-first) over touchdown pairs less than half a stride apart
    (the median interval of the left foot's touchdowns) and at most ``window`` steps."""
    tl, tr = touchdowns(left), touchdowns(right)
    left_first = right_first = 0
    if len(tl) == 0 or len(tr) == 0:
        return 0, 0
    half = np.median(np.diff(tl)) / 2 if len(tl) > 1 else window
    for t in tl:
        k = int(np.argmin(np.abs(tr - t)))
        lag = int(tr[k] - t)
        if lag == 0 or abs(lag) > window or abs(lag) >= half:
            continue
        if lag > 0:
            left_first += 1
        else:
            right_first += 1
    return left_first, right_first


def phase_offsets(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Where the right foot lands within each stride of the left foot, folded to
    0..0.5 (0.5: half a stride apart, 0: together); strides (one left touchdown to
    the next) that hold no right touchdown, or several, are skipped."""
    tl, tr = touchdowns(left), touchdowns(right)
    out = []
    for a, b in zip(tl[:-1], tl[1:]):
        inside = tr[(tr > a) & (tr <= b)]
        if len(inside) == 1:
            p = (inside[0] - a) / (b - a)
            out.append(min(p, 1.0 - p))
    return np.asarray(out, float)


def steps(left: np.ndarray, right: np.ndarray, feet: np.ndarray, ctrl_dt: float,
          min_travel: float = MIN_TRAVEL_M) -> dict[str, list[float]]:
    """Each foot's step times (s) and lengths (m): see the module docstring. ``feet`` is
    [T, 2, 3], the left and right foot positions. Keys: left_time, right_time,
    left_length, right_length (lengths empty when the episode travelled too little)."""
    feet = np.asarray(feet, float)
    air = max(1, int(round(MIN_AIR_S / ctrl_dt)))
    events = sorted([(int(t), 0) for t in landings(left, air)]
                    + [(int(t), 1) for t in landings(right, air)])
    travel = feet[-1, :, :2].mean(0) - feet[0, :, :2].mean(0) if len(feet) else np.zeros(2)
    far = np.linalg.norm(travel) >= min_travel
    heading = travel / np.linalg.norm(travel) if far else None
    out = {f"{side}_{k}": [] for side in ("left", "right") for k in ("time", "length")}
    for (t0, f0), (t1, f1) in zip(events, events[1:]):
        if f0 == f1:
            continue
        side = "left" if f1 == 0 else "right"
        out[f"{side}_time"].append((t1 - t0) * ctrl_dt)
        if far:
            out[f"{side}_length"].append(float((feet[t1, f1, :2] - feet[t1, 1 - f1, :2]) @ heading))
    return out


def asymmetry(left: list[float], right: list[float]) -> float | None:
    """|mean(left) − mean(right)| / their mean; None without a step on each side."""
    if not left or not right:
        return None
    a, b = float(np.mean(left)), float(np.mean(right))
    scale = 0.5 * (abs(a) + abs(b))
    return abs(a - b) / scale if scale > 0 else None


def steps_climbed(foot_z: np.ndarray, step_height: float, steps: int) -> int:
    """Highest step level reached by the lower foot; foot_z is [T, 2] (left, right)."""
    low = np.min(np.asarray(foot_z, float), axis=1)
    rise = low - low[0]
    level = np.rint(rise.max() / step_height) if len(rise) else 0
    return int(np.clip(level, 0, steps))


def openings_passed(pelvis: np.ndarray, wall_x, thickness: float, wall_y) -> int:
    """Walls whose far face the pelvis ([T, 3]) crossed inside the walls' y extent."""
    p = np.asarray(pelvis, float)
    if len(p) == 0:
        return 0
    passed = 0
    lo, hi = wall_y
    for wx in wall_x:
        far = wx + thickness / 2
        beyond = np.flatnonzero(p[:, 0] > far)
        if len(beyond) and p[0, 0] <= far and lo <= p[beyond[0], 1] <= hi:
            passed += 1
    return passed


def episode_metrics(trace: Mapping[str, np.ndarray], spec, ctrl_dt: float,
                    settle_steps: int = 0) -> dict:
    """Raw counts of one episode; ``trace`` maps record names to [T] series from the
    episode's first step; the gait counts skip the first ``settle_steps``."""
    foot_names = foot_records(spec)
    contacts = {n: np.asarray(trace[n])[settle_steps:] for n in foot_names}
    if foot_names == GAIT_LABELS:
        out = _biped_metrics(contacts["LeftFootContact"], contacts["RightFootContact"], ctrl_dt)
        if "LeftFoot.x" in trace:  # gait_labels records them
            feet = np.stack([np.stack([trace[f"{foot}.{c}"] for c in "xyz"], -1)
                             for foot in ("LeftFoot", "RightFoot")], 1)[settle_steps:]
            out["steps_taken"] = steps(contacts["LeftFootContact"], contacts["RightFootContact"],
                                       feet, ctrl_dt)
    else:
        out = _many_feet_metrics(contacts, ctrl_dt)
    out["sums"] = {n: float(np.sum(np.asarray(trace[n])[settle_steps:]))
                   for n in mean_labels(spec) if n in trace}
    if spec.scene.type == "stairs":
        from anima.scenes import scene_features

        opts = scene_features("stairs", spec.scene.options)["options"]
        feet = np.stack([trace["LeftFoot.z"], trace["RightFoot.z"]], 1)
        out["steps_climbed"] = steps_climbed(feet, opts["step_height"], opts["steps"])
    if spec.scene.type == "doors":
        from anima.scenes import scene_features

        f = scene_features("doors", spec.scene.options)
        pelvis = np.stack([trace["Pelvis.x"], trace["Pelvis.y"], trace["Pelvis.z"]], 1)
        out["openings_passed"] = openings_passed(pelvis, f["wall_x"], f["thickness"], f["wall_y"])
    return out


def _biped_metrics(left: np.ndarray, right: np.ndarray, ctrl_dt: float) -> dict:
    lf, rf = lead_counts(left, right, max(1, int(round(PAIR_WINDOW_S / ctrl_dt))))
    phases = phase_offsets(left, right)
    footfall_steps = max(1, int(round(FOOTFALL_S / ctrl_dt)))
    return {
        "correlation": contact_correlation(left, right),
        "left_first": lf, "right_first": rf,
        "phase_sum": float(phases.sum()), "phase_strides": len(phases),
        "flight_steps": int(np.sum((np.asarray(left) < 0.5) & (np.asarray(right) < 0.5))),
        "steps": len(left),
        "footfalls": {"left": footfall_marks(left[:footfall_steps]),
                      "right": footfall_marks(right[:footfall_steps]), "step_s": ctrl_dt},
    }


def _many_feet_metrics(contacts: Mapping[str, np.ndarray], ctrl_dt: float) -> dict:
    """Every pair of feet's contact correlation, flight and the footfall diagram."""
    from anima.labels import CONTACT_PREFIX

    names = list(contacts)
    short = {n: n.removeprefix(CONTACT_PREFIX) for n in names}
    footfall_steps = max(1, int(round(FOOTFALL_S / ctrl_dt)))
    on = np.stack([contacts[n] > 0.5 for n in names], 0)
    return {
        "pair_correlations": {f"{short[a]}|{short[b]}": contact_correlation(contacts[a], contacts[b])
                              for i, a in enumerate(names) for b in names[i + 1:]},
        "flight_steps": int(np.sum(~on.any(0))),
        "steps": on.shape[1],
        "feet_footfalls": {short[n]: footfall_marks(contacts[n][:footfall_steps]) for n in names},
        "step_s": ctrl_dt,
    }


def _summarize_many_feet(episodes: list[dict]) -> dict:
    pairs = episodes[0]["pair_correlations"]
    corr = {p: [e["pair_correlations"][p] for e in episodes
                if np.isfinite(e["pair_correlations"][p])] for p in pairs}
    steps = sum(e["steps"] for e in episodes)
    return {
        "pair_correlations": {p: float(np.mean(v)) if v else None for p, v in corr.items()},
        "gait_episodes": min(len(v) for v in corr.values()) if corr else 0,
        "flight_fraction": sum(e["flight_steps"] for e in episodes) / steps if steps else 0.0,
        "feet_footfalls": max((e["feet_footfalls"] for e in episodes),
                              key=lambda f: len(next(iter(f.values()), ""))),
        "step_s": episodes[0]["step_s"],
    }


def summarize(episodes: list[dict]) -> dict:
    """Aggregate :func:`episode_metrics` rows into eval's ``gait`` / ``stairs`` / ``doors``."""
    if not episodes:
        return {}
    many = "pair_correlations" in episodes[0]
    gait = _summarize_many_feet(episodes) if many else _summarize_biped(episodes)
    return _summarize_rest(episodes, {"gait": gait})


def _summarize_biped(episodes: list[dict]) -> dict:
    corr = [e["correlation"] for e in episodes if np.isfinite(e["correlation"])]
    lf = sum(e["left_first"] for e in episodes)
    rf = sum(e["right_first"] for e in episodes)
    steps = sum(e["steps"] for e in episodes)
    strides = sum(e.get("phase_strides", 0) for e in episodes)
    phase_sum = sum(e.get("phase_sum", 0.0) for e in episodes)
    gait = {
        "contact_correlation": float(np.mean(corr)) if corr else None,
        "gait_episodes": len(corr),
        "lead_consistency": abs(lf - rf) / (lf + rf) if lf + rf else None,
        "leading_foot": None if lf == rf else ("left" if lf > rf else "right"),
        "touchdown_pairs": lf + rf,
        "phase_offset": phase_sum / strides if strides else None,
        "phase_strides": strides,
        "flight_fraction": sum(e["flight_steps"] for e in episodes) / steps if steps else 0.0,
    }
    taken = {k: [x for e in episodes for x in e.get("steps_taken", {}).get(k, [])]
             for k in ("left_time", "right_time", "left_length", "right_length")}
    gait["step_time_asymmetry"] = asymmetry(taken["left_time"], taken["right_time"])
    gait["step_length_asymmetry"] = asymmetry(taken["left_length"], taken["right_length"])
    gait["steps_counted"] = len(taken["left_time"]) + len(taken["right_time"])
    if "footfalls" in episodes[0]:
        gait["footfalls"] = max((e["footfalls"] for e in episodes), key=lambda f: len(f["left"]))
    return gait


def _summarize_rest(episodes: list[dict], out: dict) -> dict:
    """The means and the scene's counts (stairs climbed, doors passed)."""
    steps = sum(e["steps"] for e in episodes)
    names = episodes[0].get("sums", {})
    out["means"] = {n: (sum(e["sums"][n] for e in episodes) / steps if steps else None)
                    for n in names}
    if "steps_climbed" in episodes[0]:
        climbed = [e["steps_climbed"] for e in episodes]
        out["stairs"] = {"steps_climbed_mean": float(np.mean(climbed)),
                         "steps_climbed_max": int(max(climbed))}
    if "openings_passed" in episodes[0]:
        passed = [e["openings_passed"] for e in episodes]
        out["doors"] = {"openings_passed_mean": float(np.mean(passed)),
                        "openings_passed_max": int(max(passed))}
    return out
