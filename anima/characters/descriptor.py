"""A character descriptor: the YAML file that makes an MJCF a character.

The format (docs/characters.md has a commented example)::

    name: humanoid
    mjcf: humanoid.xml                 # relative to this file
    root: torso                        # the body with the free joint
    bodies: [torso, head, ...]         # optional: observation order (default: the
                                       # root's subtree in model order)
    joints:                            # actuated joints, one strength each
      - body: lower_waist              # the child body the hinges turn
        dofs: {abdomen_z: -1, abdomen_y: +1}   # hinge -> mirror sign, action order
        torque_limit: 40               # N·m at strength 1
        kp: 80                         # PD gains, N·m/rad and N·m·s/rad
        kv: 4
        ranges: {abdomen_y: [-75, 30]} # optional: degrees, replacing the MJCF's
    pairs: {thighs: [left_thigh, right_thigh]}   # limb pairs: (left, right) joints
    roles: {pelvis: pelvis, head: head, left_foot: left_foot}
    ground_contacts: [left_foot, right_foot]     # bodies allowed to touch the ground
    poses: {stand: {}, crouch: {left_knee: -60}}  # DoF -> degrees

Axes and ranges are read from the MJCF, so they live in one place. Every rule
broken is one :class:`DescriptorError` line naming the file and the field.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml

from anima.characters import ROLES, Character, Dof, Joint
from anima.errors import UsageError

KEYS = ("name", "mjcf", "root", "bodies", "joints", "pairs", "roles", "ground_contacts", "poses")
REQUIRED = ("name", "mjcf", "root", "joints")
JOINT_KEYS = ("body", "dofs", "torque_limit", "kp", "kv", "ranges")
RANGE_SLACK_DEG = 1e-6
DEGREE_DIGITS = 9  # the MJCF's ranges, read back from radians, rounded to this


class DescriptorError(UsageError, ValueError):
    """A descriptor that breaks a rule, in one line: ``file: field: rule``."""


def load_cached(path: Path) -> Character:
    """:func:`load`, once per file version (its modification time)."""
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        raise DescriptorError(f"{path}: no such character descriptor") from None
    return _load(path, stamp)


@functools.lru_cache(maxsize=32)
def _load(path: Path, stamp: int) -> Character:
    return load(path)


def load(path: Path | str) -> Character:
    """The character that the descriptor at ``path`` describes."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise DescriptorError(f"{path}: cannot read the descriptor ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise DescriptorError(f"{path}: invalid YAML: {str(err).splitlines()[0]}") from None
    try:
        return _character(data, path)
    except _Broken as err:
        raise DescriptorError(f"{path}: {err}") from None


class _Broken(ValueError):
    """One broken rule, ``field: rule``; :func:`load` adds the file."""


def _check(ok: bool, field: str, rule: str) -> None:
    if not ok:
        raise _Broken(f"{field}: {rule}")


def _character(data: Any, path: Path) -> Character:
    _check(isinstance(data, dict), "(file)", "must be a mapping of the descriptor's keys")
    unknown = sorted(set(data) - set(KEYS))
    _check(not unknown, unknown[0] if unknown else "", f"unknown key; keys: {', '.join(KEYS)}")
    for key in REQUIRED:
        _check(key in data, key, "is required")
    name, root = _name(data, "name"), _name(data, "root")
    mjcf = (path.parent / _name(data, "mjcf")).resolve()
    model = compile_mjcf(mjcf)
    all_bodies = subtree(model, root, "root")
    _check_joint_kinds(model, all_bodies)
    bodies = tuple(data.get("bodies") or all_bodies)
    _check(bodies[0] == root, "bodies", f"must begin with the root {root!r}")
    for b in bodies:
        _check(b in all_bodies, "bodies", f"{b!r} is not a body under the root {root!r}")
    joints = tuple(_joint(model, j, i, set(bodies)) for i, j in enumerate(_list(data, "joints")))
    pairs = _pairs(data.get("pairs") or {}, joints)
    roles = _roles(data.get("roles") or {}, bodies)
    ground = _bodies(data.get("ground_contacts") or [], bodies, "ground_contacts")
    dofs = {d.name: d for j in joints for d in j.dofs}
    poses = _poses(data.get("poses") or {}, dofs)
    return Character(name=name, mjcf=mjcf, root=root, bodies=bodies, joints=joints,
                     limb_pairs=pairs, ground_ok=frozenset(ground), roles=roles,
                     poses={"stand": {}, **poses}, source=path.resolve())


def compile_mjcf(mjcf: Path) -> mujoco.MjModel:
    """The MJCF compiled as it is; a one-line rule with MuJoCo's message when it fails."""
    _check(mjcf.is_file(), "mjcf", f"no such file {str(mjcf)!r}")
    try:
        return mujoco.MjModel.from_xml_path(str(mjcf))
    except ValueError as err:
        raise _Broken(f"mjcf: {mjcf.name} does not compile: "
                      f"{' '.join(str(err).split())}") from None


def subtree(model: mujoco.MjModel, root: str, field: str) -> tuple[str, ...]:
    """The names of ``root`` and every body under it, in model order; the root must
    hang from the world by one free joint, and every body under it be named."""
    rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)
    _check(rid > 0, field, f"the MJCF has no body named {root!r}")
    j = model.body_jntadr[rid]
    _check(model.body_parentid[rid] == 0 and model.body_jntnum[rid] == 1
           and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE,
           field, f"body {root!r} must be a child of the world with one free joint")
    out = []
    for b in subtree_ids(model, rid):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        _check(bool(name), field, f"body {b} under {root!r} has no name: name every body")
        out.append(name)
    return tuple(out)


def subtree_ids(model: mujoco.MjModel, root: int) -> list[int]:
    """The ids of body ``root`` and every body under it, in model order."""
    out = []
    for b in range(root, model.nbody):
        up = b
        while up not in (0, root):
            up = model.body_parentid[up]
        if up == root:
            out.append(b)
    return out


def _check_joint_kinds(model: mujoco.MjModel, bodies: tuple[str, ...]) -> None:
    """Under the root's free joint, hinges only: a ball joint must become three hinges,
    a slide joint has no place in a character."""
    for body in bodies[1:]:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            kind = mujoco.mjtJoint(model.jnt_type[j]).name.removeprefix("mjJNT_").lower()
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint {j}"
            _check(kind == "hinge", "mjcf", f"{kind} joint {name!r} on body {body!r}: Anima "
                   "simulates hinges under the root (make a ball joint three hinges; "
                   "remove slides)")


def _name(data: dict, key: str) -> str:
    v = data[key]
    _check(isinstance(v, str) and v.strip() != "", key, "must be a non-empty string")
    return v


def _list(data: dict, key: str) -> list:
    v = data[key]
    _check(isinstance(v, list) and len(v) > 0, key, "must be a non-empty list")
    return v


def _number(v: Any, field: str, positive: bool = True) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
    _check(ok and (v > 0 or not positive), field,
           "must be a positive number" if positive else "must be a number")
    return float(v)


def _joint(model: mujoco.MjModel, data: Any, i: int, bodies: set[str]) -> Joint:
    at = f"joints[{i}]"
    _check(isinstance(data, dict), at, "must be a mapping with body, dofs, torque_limit, kp, kv")
    unknown = sorted(set(data) - set(JOINT_KEYS))
    _check(not unknown, f"{at}.{unknown[0] if unknown else ''}",
           f"unknown key; keys: {', '.join(JOINT_KEYS)}")
    for key in ("body", "dofs", "torque_limit", "kp", "kv"):
        _check(key in data, f"{at}.{key}", "is required")
    body = data["body"]
    _check(body in bodies, f"{at}.body", f"{body!r} is not one of the character's bodies")
    dofs = data["dofs"]
    _check(isinstance(dofs, dict) and dofs, f"{at}.dofs", "must map hinge joint names to mirror signs")
    ranges = data.get("ranges") or {}
    _check(isinstance(ranges, dict) and set(ranges) <= set(dofs), f"{at}.ranges",
           "must map some of the joint's DoFs to [low, high] degrees")
    return Joint(body, tuple(_dof(model, n, s, body, ranges.get(n), f"{at}.dofs.{n}")
                             for n, s in dofs.items()),
                 torque_limit=_number(data["torque_limit"], f"{at}.torque_limit"),
                 kp=_number(data["kp"], f"{at}.kp"), kv=_number(data["kv"], f"{at}.kv", False))


def _dof(model: mujoco.MjModel, name: str, sign: Any, body: str, given_range, at: str) -> Dof:
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, str(name))
    _check(j >= 0, at, f"the MJCF has no joint named {name!r}")
    kind = mujoco.mjtJoint(model.jnt_type[j]).name.removeprefix("mjJNT_").lower()
    _check(kind == "hinge", at, f"is a {kind} joint; Anima actuates hinges (convert a ball "
           "joint into three hinges, drop slides)")
    owner = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[j])
    _check(owner == body, at, f"turns body {owner!r}, not {body!r}")
    _check(sign in (1, -1), at, "mirror sign must be +1 or -1")
    if given_range is not None:
        ok = (isinstance(given_range, list) and len(given_range) == 2
              and all(isinstance(v, (int, float)) for v in given_range)
              and given_range[0] < given_range[1])
        _check(ok, at.replace(".dofs.", ".ranges."), "must be [low, high] degrees, low < high")
        lo, hi = map(float, given_range)
    else:
        _check(bool(model.jnt_limited[j]), at, "the hinge has no range: give one in ranges")
        lo, hi = (round(float(v), DEGREE_DIGITS) for v in np.degrees(model.jnt_range[j]))
    axis = tuple(float(a) for a in model.jnt_axis[j])
    return Dof(str(name), axis, (float(lo), float(hi)), int(sign))


def _pairs(data: Any, joints: tuple[Joint, ...]) -> dict[str, tuple[str, str]]:
    _check(isinstance(data, dict), "pairs", "must map pair names to [left joint, right joint]")
    by_name = {j.name: j for j in joints}
    out = {}
    for pair, lr in data.items():
        at = f"pairs.{pair}"
        _check(isinstance(lr, list) and len(lr) == 2 and all(n in by_name for n in lr), at,
               "must be [left, right], two of the joints' bodies")
        left, right = by_name[lr[0]], by_name[lr[1]]
        _check(len(left.dofs) == len(right.dofs), at,
               f"{left.name!r} has {len(left.dofs)} DoFs, {right.name!r} {len(right.dofs)}")
        for dl, dr in zip(left.dofs, right.dofs):
            _check(dl.mirror == dr.mirror, at, f"{dl.name!r} and {dr.name!r} need the same mirror sign")
            mirrored = (dl.range_deg if dl.mirror > 0
                        else (-dl.range_deg[1], -dl.range_deg[0]))
            _check(np.allclose(mirrored, dr.range_deg, atol=RANGE_SLACK_DEG), at,
                   f"{dr.name!r} range {list(dr.range_deg)} is not the mirror (sign "
                   f"{dl.mirror:+d}) of {dl.name!r} range {list(dl.range_deg)}: set ranges "
                   "to match")
        out[str(pair)] = (left.name, right.name)
    return out


def _roles(data: Any, bodies: tuple[str, ...]) -> dict[str, str]:
    _check(isinstance(data, dict), "roles", "must map roles to body names")
    for role, body in data.items():
        _check(role in ROLES, f"roles.{role}", f"unknown role; roles: {', '.join(ROLES)}")
        _check(body in bodies, f"roles.{role}", f"{body!r} is not one of the character's bodies")
    return {str(k): str(v) for k, v in data.items()}


def _bodies(data: Any, bodies: tuple[str, ...], field: str) -> list[str]:
    _check(isinstance(data, list), field, "must be a list of body names")
    for b in data:
        _check(b in bodies, field, f"{b!r} is not one of the character's bodies")
    return [str(b) for b in data]


def _poses(data: Any, dofs: dict[str, Dof]) -> dict[str, dict[str, float]]:
    _check(isinstance(data, dict), "poses", "must map pose names to {DoF: degrees}")
    out = {}
    for name, pose in data.items():
        _check(isinstance(pose, dict) or pose is None, f"poses.{name}", "must map DoFs to degrees")
        for dof, deg in (pose or {}).items():
            at = f"poses.{name}.{dof}"
            _check(dof in dofs, at, "is not one of the character's DoFs")
            lo, hi = dofs[dof].range_deg
            _check(lo - RANGE_SLACK_DEG <= _number(deg, at, False) <= hi + RANGE_SLACK_DEG, at,
                   f"must be within the DoF's range [{lo:g}, {hi:g}]")
        out[str(name)] = {str(k): float(v) for k, v in (pose or {}).items()}
    return out
