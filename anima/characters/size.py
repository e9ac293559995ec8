"""A character's size: what its labels read when it stands in its ``stand`` pose.

Specs state targets in metres for their character; ``anima check`` compares a
height target or a length tolerance with these figures to warn about values
written for another body (:func:`anima.spec.lint.warnings`).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from anima.characters import Character


@dataclasses.dataclass(frozen=True)
class Stature:
    height: float  # m, the top of the character above the ground
    span: float  # m, its largest horizontal extent (length or width)
    labels: dict[str, float]  # scalar label -> its value standing still


_MEASURED: dict[str, Stature] = {}  # descriptor (or bundled name) -> its stature


def standing(char: Character) -> Stature:
    """The character's stature, measured once per descriptor."""
    key = str(char.source or char.name)
    if key not in _MEASURED:
        _MEASURED[key] = _measure(char)
    return _MEASURED[key]


def _measure(char: Character) -> Stature:
    from anima import labels
    from anima.physics.model import build, character_geoms

    model, layout = build(char, pose_deg=char.poses.get("stand", {}))
    data = mujoco.MjData(model)
    data.qpos[:] = layout.qpos0
    mujoco.mj_forward(model, data)
    ids = layout.body_ids
    geoms = character_geoms(model, ids)
    top = float(np.max(data.geom_xpos[geoms, 2] + model.geom_rbound[geoms]))
    lo = np.min(data.geom_xpos[geoms, :2] - model.geom_rbound[geoms, None], axis=0)
    hi = np.max(data.geom_xpos[geoms, :2] + model.geom_rbound[geoms, None], axis=0)
    frame = _still_frame(data, layout, char)
    values = {}
    for name, lab in labels.REGISTRY.items():
        if lab.kind != "scalar" or not set(lab.roles) <= set(char.roles):
            continue
        try:
            values[name] = float(np.asarray(lab.fn(frame)).reshape(-1)[0])
        except Exception:  # a plugin label that needs more than a still frame
            continue
    return Stature(top, float(np.max(hi - lo)), values)


def _still_frame(data, layout, char: Character):
    from anima.labels import Frame

    ids = layout.body_ids
    one = lambda x: np.asarray(x, np.float32)[None]  # noqa: E731
    nb, nd = len(ids), len(layout.dof_qpos_adr)
    na = nd + len(char.joints)
    return Frame(
        xpos=one(data.xpos[ids]), xquat=one(data.xquat[ids]), xipos=one(data.xipos[ids]),
        linvel=np.zeros((1, nb, 3), np.float32), angvel=np.zeros((1, nb, 3), np.float32),
        com=one(data.subtree_com[ids[0]]), com_vel=np.zeros((1, 3), np.float32),
        contact=np.zeros((1, nb), np.float32), q=one(data.qpos[layout.dof_qpos_adr]),
        qd=np.zeros((1, nd), np.float32), torque=np.zeros((1, nd), np.float32),
        action=np.zeros((1, na), np.float32), prev_action=np.zeros((1, na), np.float32),
        names=tuple(char.bodies), roles=tuple(sorted(char.roles.items())))
