"""Character descriptors: everything the engine needs to know about a body plan.

A descriptor is data, kept apart from the engine code: the MJCF file, the body
names, the actuated joints with their degrees of freedom (axis, range, mirror
sign), the limb pairs that symmetry constraints act on, and which bodies may
touch the ground. A second character is a second descriptor, not a fork.

Conventions: MuJoCo's world, x forward, y left, z up. A DoF's ``mirror`` is its
sign under the sagittal mirror (y -> -y) in normalized action space: +1 for a
rotation about the lateral (y) axis (flexion), -1 for one about x or z
(abduction, twist), given that each right-side DoF uses the same axis as its
left twin and the mirrored range ``[-hi, -lo]``.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

HERE = Path(__file__).parent


@dataclasses.dataclass(frozen=True)
class Dof:
    """One actuated degree of freedom: a hinge joint in MJCF named ``name``."""

    name: str
    axis: tuple[float, float, float]
    range_deg: tuple[float, float]
    mirror: int  # +1 or -1, see the module docstring


@dataclasses.dataclass(frozen=True)
class Joint:
    """One actuated joint between a body and its parent: 1 to 3 DoFs, one strength."""

    name: str  # the child body's name
    dofs: tuple[Dof, ...]
    torque_limit: float  # N·m, the torque at strength 1
    kp: float  # PD stiffness, N·m/rad
    kv: float  # PD damping, N·m·s/rad


@dataclasses.dataclass(frozen=True)
class Character:
    name: str
    mjcf: Path
    root: str
    bodies: tuple[str, ...]  # every body, root first (observation order; MuJoCo ids via Layout)
    joints: tuple[Joint, ...]  # actuated joints; their DoFs give the action order
    limb_pairs: dict[str, tuple[str, str]]  # pair name -> (left joint, right joint)
    ground_ok: frozenset[str]  # bodies allowed to touch the ground
    # named bodies the info labels read (role -> body name)
    roles: dict[str, str]
    poses: dict[str, dict[str, float]]  # built-in named poses, DoF name -> degrees

    @functools.cached_property
    def dofs(self) -> tuple[Dof, ...]:
        return tuple(d for j in self.joints for d in j.dofs)

    @functools.cached_property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dofs)

    @property
    def n_dof(self) -> int:
        return len(self.dofs)

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)


def get(name: str) -> Character:
    """The bundled character called ``name``."""
    return CHARACTERS[name]


from anima.characters.walker import WALKER  # noqa: E402

CHARACTERS: dict[str, Character] = {WALKER.name: WALKER}
