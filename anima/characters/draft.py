"""``anima character init``: draft a descriptor from an MJCF.

The draft is what can be read off the model, each choice said in a comment:

- the root: the world's child with a free joint and the most bodies under it;
- joints: every body's hinges, one joint (one strength) per body; ball, slide
  and extra free joints are refused, one line each;
- pairs: bodies whose names differ only by a side token (``left_``/``right_``,
  ``_l``/``_r``, ``L``/``R`` prefixes and suffixes, any case), kept only where
  the mirrored body positions match; bodies the names do not pair but whose
  mirror image is another body are reported, not paired;
- mirror signs: from the hinge axes in the world at the model's reference pose,
  under the sagittal mirror (:func:`anima.characters.mirror_sign`); a pair whose
  right range is not the mirrored left one gets the mirrored left range;
- roles from names (pelvis, chest, head, hands, feet), blank where unsure;
- torque limits from the model's actuators where one drives the hinge (gear times
  the control or force range), else from the masses the joint carries; PD gains
  kp = 2, kv = 0.1 per N·m of torque limit (the Walker's ratios);
- ground contacts: the feet by role, else bodies named like feet.

:func:`draft` returns the YAML text and the notes: what it could not decide.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import mujoco
import numpy as np

from anima.characters import MIRROR, mirror_sign
from anima.characters.descriptor import DescriptorError, _Broken, compile_mjcf, subtree_ids

GRAVITY = 9.81
KP_PER_NM, KV_PER_NM = 2.0, 0.1  # PD gains per N·m of torque limit
PAIR_TOLERANCE = 0.02  # m (plus 2% of the distance): mirrored body origins that match
FOOT_WORDS = ("foot", "feet", "toe", "paw", "hoof")
_SIDE_PATTERNS = (  # (regex with groups before / side / after, how to write the other side)
    re.compile(r"^(.*?)(left|right)(.*)$", re.IGNORECASE),
    re.compile(r"^(.*[_\-.])([lr])$", re.IGNORECASE),
    re.compile(r"^([lr])([_\-.].*)$", re.IGNORECASE),
    re.compile(r"^([LR])([A-Z].*)$"),
    re.compile(r"^(.*[a-z])([LR])$"),
)


class DraftError(DescriptorError):
    """An MJCF that cannot become a character: one line."""


@dataclasses.dataclass
class Draft:
    text: str  # the descriptor, YAML with comments
    notes: list[str]  # what the draft could not decide (one line each)


def side_of(name: str) -> tuple[str, str] | None:
    """("left" | "right", the other side's name) when ``name`` carries a side token."""
    for pattern in _SIDE_PATTERNS:
        m = pattern.match(name)
        if not m:
            continue
        groups = m.groups()
        i = next(k for k, g in enumerate(groups) if g.lower() in ("left", "right", "l", "r"))
        token = groups[i]
        side = "left" if token.lower() in ("left", "l") else "right"
        swap = {"left": "right", "right": "left", "l": "r", "r": "l"}[token.lower()]
        if token.isupper():
            swap = swap.upper()
        elif token[0].isupper():
            swap = swap.capitalize()
        return side, "".join(groups[:i]) + swap + "".join(groups[i + 1:])
    return None


def pair_name(left: str) -> str:
    """A pair's name: the left body's name without its side token."""
    for pattern in _SIDE_PATTERNS:
        m = pattern.match(left)
        if m:
            rest = "".join(g for g in m.groups() if g.lower() not in ("left", "l"))
            return rest.strip("_-. ") or left
    return left


def draft(mjcf: Path, name: str | None = None) -> Draft:
    """The descriptor draft for ``mjcf`` (paths in it relative to the MJCF's folder)."""
    try:
        model = compile_mjcf(mjcf)
    except _Broken as err:
        raise DraftError(f"{mjcf}: {err}") from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    notes: list[str] = []
    root = _root(model, mjcf, notes)
    bodies = subtree_ids(model, root)
    _refuse_other_joints(model, bodies, mjcf)
    names = {b: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in bodies}
    unnamed = [b for b in bodies if not names[b]]
    if unnamed:
        raise DraftError(f"{mjcf}: body {unnamed[0]} under the root has no name: name every "
                         "body in the MJCF (Anima refers to bodies by name)")
    pairs = _pairs(model, data, bodies, names, notes)
    roles = _roles(model, bodies, names, root, notes)
    ground = _ground(bodies, names, roles, notes)
    joints = _joints(model, data, bodies, names, pairs, ground, notes)
    _note_actuators(model, notes)
    return Draft(_yaml(name or mjcf.stem, mjcf.name, names, root, joints, pairs, roles, ground),
                 notes)


def _root(model: mujoco.MjModel, mjcf: Path, notes: list[str]) -> int:
    free = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0
            and any(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
                    for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))]
    if not free:
        raise DraftError(f"{mjcf}: no body hangs from the world by a free joint: the "
                         "character's root needs one (<freejoint/>)")
    root = max(free, key=lambda b: len(subtree_ids(model, b)))
    others = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in free if b != root]
    if others:
        notes.append(f"root {_name(model, root)!r} (most bodies); left out, with the rest of "
                     f"the world: {', '.join(map(repr, others))}")
    return root


def _name(model: mujoco.MjModel, b: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}"


def _refuse_other_joints(model: mujoco.MjModel, bodies: list[int], mjcf: Path) -> None:
    for b in bodies:
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            kind = int(model.jnt_type[j])
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint {j}"
            if kind == mujoco.mjtJoint.mjJNT_BALL:
                raise DraftError(f"{mjcf}: ball joint {jname!r} (body {_name(model, b)!r}): "
                                 "Anima actuates hinges; replace it with three hinges")
            if kind == mujoco.mjtJoint.mjJNT_SLIDE:
                raise DraftError(f"{mjcf}: slide joint {jname!r} (body {_name(model, b)!r}): "
                                 "Anima actuates hinges only; remove it or make it a hinge")
            if kind == mujoco.mjtJoint.mjJNT_FREE and b != bodies[0]:
                raise DraftError(f"{mjcf}: free joint {jname!r} on body {_name(model, b)!r} "
                                 "under the root: only the root may be free")


def _pairs(model, data, bodies, names, notes) -> dict[int, int]:
    """left body id -> right body id, confirmed by mirrored positions."""
    by_name = {n: b for b, n in names.items()}
    pairs: dict[int, int] = {}
    for b in bodies:
        side = side_of(names[b])
        if side is None or side[0] != "left":
            continue
        other = by_name.get(side[1])
        if other is None:
            notes.append(f"body {names[b]!r} has no right twin named {side[1]!r}: not paired")
        elif _mirrored(data, b, other):
            pairs[b] = other
        else:
            notes.append(f"bodies {names[b]!r} and {side[1]!r} are named as a pair but are not "
                         "mirror images of each other: not paired")
    paired = set(pairs) | set(pairs.values())
    for b in bodies:
        if b in paired or abs(data.xpos[b, 1]) < PAIR_TOLERANCE:
            continue
        twins = [o for o in bodies if o != b and o not in paired and _mirrored(data, b, o)]
        if twins and data.xpos[b, 1] > 0:
            notes.append(f"body {names[b]!r} mirrors {names[twins[0]]!r} but their names do not "
                         "say left and right: pair them by hand if they are a limb pair")
    return pairs


def _mirrored(data, a: int, b: int) -> bool:
    pa, pb = data.xpos[a], data.xpos[b]
    return float(np.linalg.norm(MIRROR @ pa - pb)) <= PAIR_TOLERANCE + 0.02 * float(np.linalg.norm(pa))


def _roles(model, bodies, names, root, notes) -> dict[str, int]:
    def find(words, side=None) -> int | None:
        hits = [b for b in bodies if any(w in names[b].lower() for w in words)
                and (side is None or (side_of(names[b]) or ("", ""))[0] == side)]
        return hits[0] if len(hits) == 1 else None

    roles = {"pelvis": find(("pelvis", "hips")) or root,
             "chest": find(("chest", "thorax", "upper_torso")) or (
                 root if find(("pelvis", "hips")) and "torso" in names[root].lower() else None),
             "head": find(("head",))}
    for side in ("left", "right"):
        roles[f"{side}_hand"] = find(("hand", "wrist"), side)
        roles[f"{side}_foot"] = find(("foot",), side) or find(("toe", "ankle"), side)
        roles[f"{side}_upper_arm"] = find(("upper_arm", "upperarm", "humerus"), side)
        roles[f"{side}_forearm"] = find(("forearm", "lower_arm", "lowerarm"), side)
    unsure = [r for r, b in roles.items() if b is None]
    if unsure:
        notes.append(f"roles left blank (no single body named for them): {', '.join(unsure)}")
    return {r: b for r, b in roles.items() if b is not None}


def _ground(bodies, names, roles, notes) -> list[int]:
    feet = [roles[r] for r in ("left_foot", "right_foot") if r in roles]
    named = [b for b in bodies if any(w in names[b].lower() for w in FOOT_WORDS)]
    ground = named if len(named) > len(feet) else feet
    if not ground:
        notes.append("no body looks like a foot: ground_contacts is empty (any contact but "
                     "the allowed ones ends an episode): list the feet")
    return ground


@dataclasses.dataclass
class _Joint:
    body: int
    dofs: list[tuple[str, int]]  # (hinge name, mirror sign)
    ranges: dict[str, tuple[float, float, str]]  # hinge -> (lo, hi, why) replacing the MJCF's
    torque_limit: float
    limit_from: str


def _joints(model, data, bodies, names, pairs, ground, notes) -> list[_Joint]:
    right_of = dict(pairs)
    left_of = {r: l for l, r in pairs.items()}
    out = []
    for b in bodies[1:]:
        hinges = [j for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
                  if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        if not hinges:
            continue
        twin = right_of.get(b, left_of.get(b))
        twin_hinges = [] if twin is None else [
            j for j in range(model.body_jntadr[twin], model.body_jntadr[twin] + model.body_jntnum[twin])
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        dofs, ranges = [], {}
        for k, j in enumerate(hinges):
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            other = twin_hinges[k] if k < len(twin_hinges) else j
            if twin is not None and len(twin_hinges) != len(hinges):
                notes.append(f"bodies {names[b]!r} and {names[twin]!r} have different hinges: "
                             "remove the pair or fix the MJCF")
                other = j
            sign = mirror_sign(data.xaxis[j], data.xaxis[other])
            if sign is None:
                notes.append(f"hinge {jname!r}: its axis has no mirror image among "
                             f"{'its twin' if other != j else 'itself'}: mirror sign set to +1, check it")
                sign = 1
            dofs.append((jname, sign))
            if b in left_of and model.jnt_limited[j]:
                lo, hi = np.degrees(model.jnt_range[other])
                want = (lo, hi) if sign > 0 else (-hi, -lo)
                have = np.degrees(model.jnt_range[j])
                if not np.allclose(want, have, atol=1e-6):
                    lname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, other)
                    ranges[jname] = (float(want[0]), float(want[1]),
                                     f"the MJCF has [{have[0]:g}, {have[1]:g}]; mirrored from {lname}")
                    notes.append(f"hinge {jname!r}: range [{have[0]:g}, {have[1]:g}] is not the mirror "
                                 f"of {lname!r} range: the draft mirrors {lname!r}; check it")
            elif not model.jnt_limited[j]:
                ranges[jname] = (-90.0, 90.0, "the MJCF gives no range: a guess, check it")
                notes.append(f"hinge {jname!r} has no range: the draft guesses [-90, 90] degrees")
        limit, source = _torque_limit(model, data, b, hinges, ground, bodies)
        out.append(_Joint(b, dofs, ranges, limit, source))
    if pairs:
        _share_limits(out, pairs)
    return out


def _torque_limit(model, data, body, hinges, ground, bodies) -> tuple[float, str]:
    """The joint's torque limit and where it came from (a comment for the draft)."""
    from_actuators = []
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] in hinges:
            gear = abs(model.actuator_gear[a, 0])
            if model.actuator_forcelimited[a]:
                from_actuators.append(float(np.abs(model.actuator_forcerange[a]).max()))
            elif model.actuator_ctrllimited[a] and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED \
                    and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
                from_actuators.append(float(gear * np.abs(model.actuator_ctrlrange[a]).max()
                                            * model.actuator_gainprm[a, 0]))
    if from_actuators:
        return round(max(from_actuators), 3), "from the model's actuators (gear x control range)"
    sub = subtree_ids(model, body)
    carries_ground = any(g in sub for g in ground)
    total = float(model.body_subtreemass[bodies[0]])
    mass = total * 2.0 / max(len(ground), 1) if carries_ground else float(model.body_subtreemass[body])
    anchor = data.xanchor[hinges[0]]
    reach = max(float(np.linalg.norm(data.xpos[b] - anchor)) for b in sub)
    reach = max(reach, float(model.body_subtreemass[body] and np.linalg.norm(data.subtree_com[body] - anchor)))
    limit = max(GRAVITY * mass * max(reach, 0.05), 1.0)
    why = ("the body's weight shared by the feet" if carries_ground else "the limb's weight")
    return round(limit, 1), f"from the masses: {why} x {max(reach, 0.05):.2f} m lever"


def _note_actuators(model: mujoco.MjModel, notes: list[str]) -> None:
    if model.nu == 0:
        return
    on_tendons = sum(1 for a in range(model.nu)
                     if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT)
    notes.append(f"the model's {model.nu} actuators are replaced by Anima's PD actuators, one "
                 "per hinge; motors on a hinge gave its joint's torque limit (gear x range)"
                 + (f"; {on_tendons} drive tendons or sites, so those joints' limits come "
                    "from the masses" if on_tendons else ""))


def _share_limits(joints: list[_Joint], pairs: dict[int, int]) -> None:
    """A pair's two joints get the larger of their two limits (one strength, mirrored)."""
    by_body = {j.body: j for j in joints}
    for left, right in pairs.items():
        if left in by_body and right in by_body:
            a, b = by_body[left], by_body[right]
            a.torque_limit = b.torque_limit = max(a.torque_limit, b.torque_limit)


def _yaml(name, mjcf, names, root, joints, pairs, roles, ground) -> str:
    """The descriptor's YAML, each choice said in a comment."""
    lines = [f"# Drafted by `anima character init {mjcf}`: review it, then name this file",
             "# in a spec (character: this.yaml). docs/characters.md explains each key.",
             f"name: {name}",
             f"mjcf: {mjcf}",
             f"root: {names[root]}",
             "# actuated joints: a body's hinges, one strength each. Mirror signs (+1/-1) come",
             "# from the hinge axes under the sagittal mirror; kp = 2, kv = 0.1 per N*m of limit.",
             "joints:"]
    for j in joints:
        dofs = ", ".join(f"{n}: {s:+d}" for n, s in j.dofs)
        limit = f"{j.torque_limit:g}"
        lines += [f"  - body: {names[j.body]}",
                  f"    dofs: {{{dofs}}}",
                  f"    torque_limit: {limit}  # N*m, {j.limit_from}",
                  f"    kp: {KP_PER_NM * j.torque_limit:g}",
                  f"    kv: {KV_PER_NM * j.torque_limit:g}"]
        if j.ranges:
            lines.append("    ranges:")
            lines += [f"      {n}: [{lo:g}, {hi:g}]  # {why}" for n, (lo, hi, why) in j.ranges.items()]
    lines.append("# limb pairs (left, right), found from the names and confirmed by the")
    lines.append("# mirrored body positions")
    jointed = {j.body for j in joints}
    lines += _mapping("pairs", {pair_name(names[l]): f"[{names[l]}, {names[r]}]"
                                for l, r in pairs.items() if l in jointed and r in jointed})
    lines.append("# roles the info labels read; a missing role makes its labels unavailable")
    lines += _mapping("roles", {r: names[b] for r, b in roles.items()})
    lines.append("# bodies allowed to touch the ground (any other contact ends an episode)")
    lines.append(f"ground_contacts: [{', '.join(names[b] for b in ground)}]")
    lines.append("poses:")
    lines.append("  stand: {}  # every hinge at 0: the MJCF's reference pose")
    return "\n".join(lines) + "\n"


def _mapping(key: str, entries: dict[str, str]) -> list[str]:
    """``key:`` and one indented line per entry, or ``key: {}`` when there are none."""
    if not entries:
        return [f"{key}: {{}}"]
    return [f"{key}:"] + [f"  {k}: {v}" for k, v in entries.items()]

