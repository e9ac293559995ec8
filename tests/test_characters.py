"""Characters as files: descriptors, `anima character init`, symmetry checked by
forward kinematics, roles, and the MJCF rules (tests/test_character_learning.py
trains each bundled character)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from anima import characters
from anima.characters import MIRROR, descriptor, draft as draft_lib
from anima.physics.model import build

ROOT = Path(__file__).resolve().parents[1]
DM = ROOT / "anima" / "characters" / "dm_control"


def _mirror_error(char: characters.Character, rng: np.random.Generator) -> float:
    """The largest distance (m) between a right geom and the mirror image of its left
    twin, over random left-side poses mirrored through the descriptor (pairs' DoFs by
    the left DoF's mirror sign, midline DoFs at 0), with the root upright at y = 0."""
    model, layout = build(char)
    data = mujoco.MjData(model)
    slot = {d.name: i for i, d in enumerate(char.dofs)}
    worst = 0.0
    for _ in range(8):
        data.qpos[:] = layout.qpos0
        data.qpos[layout.root_qpos_adr + 1] = 0.0
        for left, right in char.limb_pairs.values():
            for dl, dr in zip(char.joint(left).dofs, char.joint(right).dofs):
                lo, hi = np.radians(dl.range_deg)
                q = rng.uniform(lo, hi)
                data.qpos[layout.dof_qpos_adr[slot[dl.name]]] = q
                data.qpos[layout.dof_qpos_adr[slot[dr.name]]] = dl.mirror * q
        mujoco.mj_kinematics(model, data)
        for left, right in char.limb_pairs.values():
            for gl, gr in _twin_geoms(model, left, right):
                worst = max(worst, float(np.linalg.norm(MIRROR @ data.geom_xpos[gl]
                                                        - data.geom_xpos[gr])))
    return worst


def _twin_geoms(model, left: str, right: str):
    """(left geom, right geom) pairs of two twin bodies, in model order; a geom's centre
    turns with its body's own hinges, a body's origin does not."""
    geoms = lambda n: np.flatnonzero(model.geom_bodyid == model.body(n).id)  # noqa: E731
    gl, gr = geoms(left), geoms(right)
    assert len(gl) == len(gr) > 0, (left, right)
    return list(zip(gl, gr))


@pytest.mark.parametrize("name", list(characters.BUNDLED))
def test_mirrored_left_poses_put_the_right_side_at_the_mirror_image(name):
    char = characters.get(name)
    assert char.limb_pairs, name
    assert _mirror_error(char, np.random.default_rng(0)) < 1e-6


def test_a_wrong_mirror_sign_is_caught_by_the_kinematics():
    char = characters.get("quadruped")
    joints = list(char.joints)
    hip = char.joint("hip_front_left")
    i = joints.index(hip)
    bad = hip.dofs[0].__class__(hip.dofs[0].name, hip.dofs[0].axis, hip.dofs[0].range_deg,
                                -hip.dofs[0].mirror)
    joints[i] = hip.__class__(hip.name, (bad, *hip.dofs[1:]), hip.torque_limit, hip.kp, hip.kv)
    import dataclasses

    broken = dataclasses.replace(char, joints=tuple(joints))
    assert _mirror_error(broken, np.random.default_rng(0)) > 0.05
