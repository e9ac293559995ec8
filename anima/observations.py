"""Observations: what the policy sees, built from a :class:`anima.labels.Frame`.

Everything is in the character's *heading frame* (the pelvis's yaw removed,
origin under the pelvis), so that a policy does not depend on where it stands
or which way it faces; the heading itself is observed as (cos, sin) so that
world-frame goals such as CoMVelX stay learnable.

Layout, per simulation (see :func:`names`)::

    per body (NB × 16): position rel. pelvis (3), orientation as two matrix
                        columns (6), linear velocity (3), angular velocity (3),
                        ground contact (1)
    pelvis height (1), heading cos/sin (2)
    per real-time scalar: target, current (2)
    per real-time position: target (3), current (3), horizontal offset from
                        the pelvis and height, in the heading frame
"""

from __future__ import annotations

import jax.numpy as jnp

from anima.labels import Frame

PER_BODY = ("px", "py", "pz", "r00", "r10", "r20", "r01", "r11", "r21",
            "vx", "vy", "vz", "wx", "wy", "wz", "contact")


def size(n_bodies: int, n_scalars: int, n_positions: int) -> int:
    return n_bodies * len(PER_BODY) + 3 + 2 * n_scalars + 6 * n_positions


def names(bodies, scalar_labels, position_labels) -> list[str]:
    """One name per observation slot, in order (for export sidecars and debugging)."""
    out = [f"{b}.{s}" for b in bodies for s in PER_BODY]
    out += ["pelvis.height", "heading.cos", "heading.sin"]
    for lab in scalar_labels:
        out += [f"{lab}.target", f"{lab}.current"]
    for lab in position_labels:
        out += [f"{lab}.target.{c}" for c in "xyz"] + [f"{lab}.current.{c}" for c in "xyz"]
    return out


def quat_to_mat(q):
    """(w, x, y, z) quaternions [..., 4] -> rotation matrices [..., 3, 3]."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def heading(frame: Frame, root: int):
    """(cos yaw, sin yaw) of the root's forward (x) axis projected on the ground, [B] each."""
    r = quat_to_mat(frame.xquat[:, root])
    fx, fy = r[:, 0, 0], r[:, 1, 0]
    norm = jnp.sqrt(fx * fx + fy * fy) + 1e-9
    return fx / norm, fy / norm


def to_heading(v, cos, sin):
    """World vectors [B, ..., 3] into the heading frame (rotate by -yaw)."""
    shape = (-1,) + (1,) * (v.ndim - 2)
    c, s = cos.reshape(shape), sin.reshape(shape)
    x, y = v[..., 0], v[..., 1]
    return jnp.stack([c * x + s * y, -s * x + c * y, v[..., 2]], -1)


def localize(points, frame: Frame, root: int, cos, sin):
    """World points [B, K, 3] -> horizontal offset from the root and height, heading frame."""
    offset = points - frame.xpos[:, root:root + 1] * jnp.array([1.0, 1.0, 0.0])
    return to_heading(offset, cos, sin)


def observe(frame: Frame, root: int, scalars, scalar_targets, positions, position_targets):
    """The observation vectors, float32 [B, size].

    Args:
      frame: the state.
      root: index of the root body.
      scalars, scalar_targets: [B, S] current values and targets of real-time scalars.
      positions, position_targets: [B, P, 3] world positions and their targets.
    """
    b = frame.xpos.shape[0]
    cos, sin = heading(frame, root)
    rel = to_heading(frame.xpos - frame.xpos[:, root:root + 1], cos, sin)        # [B, NB, 3]
    mats = quat_to_mat(frame.xquat)                                                # [B, NB, 3, 3]
    rot = to_heading(jnp.swapaxes(mats[..., :2], -1, -2), cos, sin)               # [B, NB, 2, 3]
    lin = to_heading(frame.linvel, cos, sin)                                       # [B, NB, 3]
    ang = to_heading(frame.angvel, cos, sin)                                       # [B, NB, 3]
    per_body = jnp.concatenate(
        [rel, rot.reshape(b, -1, 6), lin, ang, frame.contact[..., None]], -1)     # [B, NB, 16]
    parts = [
        per_body.reshape(b, -1),
        frame.xpos[:, root, 2:3],                                                  # [B, 1]
        jnp.stack([cos, sin], -1),                                                 # [B, 2]
        jnp.stack([scalar_targets, scalars], -1).reshape(b, -1),                   # [B, 2S]
        localize(position_targets, frame, root, cos, sin).reshape(b, -1, 3),      # [B, P, 3]
        localize(positions, frame, root, cos, sin).reshape(b, -1, 3),             # [B, P, 3]
    ]
    p = positions.shape[1]
    tail = jnp.concatenate([parts[4], parts[5]], -1).reshape(b, 6 * p)
    return jnp.concatenate(parts[:4] + [tail], -1)
