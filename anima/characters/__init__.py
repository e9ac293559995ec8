"""Characters: everything the engine needs to know about a body plan.

A character is an MJCF file and a *descriptor*, a short YAML file beside it
(:mod:`anima.characters.descriptor` reads it, docs/characters.md describes
it): the root body, the actuated hinge joints grouped by body into joints with
one strength each, the limb pairs that symmetry constraints act on, the roles
the info labels read (pelvis, head, hands, feet...), the bodies allowed to
touch the ground and the built-in poses. The engine reads nothing else about a
body: a new character is a new pair of files, not code.

Bundled characters are named (``character: walker``); any other is a path to
its descriptor, relative to the spec (``character: robots/dog.yaml``).

Conventions: MuJoCo's world, x forward, y left, z up; the sagittal mirror is
y -> -y. A DoF's ``mirror`` is the sign its angle takes under that mirror: for
a right-side DoF's left twin, the right angle that mirrors a left angle q is
``mirror * q``; for a DoF on the midline, the mirrored pose has ``mirror * q``
on the DoF itself. A hinge about axis a mirrors to a hinge about -M·a
(M = diag(1, -1, 1): an axis is a pseudovector), so the sign comes from the
axes (:func:`mirror_sign`). Normalized actions mirror the same way where the
right range is ``mirror`` times the left one (the descriptor checks it).
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
BUNDLED = {  # name -> descriptor, relative to HERE
    "walker": "walker/walker.yaml",
    "humanoid": "dm_control/humanoid.yaml",
    "quadruped": "dm_control/quadruped.yaml",
}
DESCRIPTOR_SUFFIXES = (".yaml", ".yml")
MIRROR = np.diag([1.0, -1.0, 1.0])


@dataclasses.dataclass(frozen=True)
class Dof:
    """One actuated degree of freedom: a hinge joint in MJCF named ``name``."""

    name: str
    axis: tuple[float, float, float]  # in its body's frame, as the MJCF has it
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
    roles: dict[str, str]  # role the info labels read (see ROLES) -> body name
    poses: dict[str, dict[str, float]]  # built-in named poses, DoF name -> degrees
    source: Path | None = None  # the descriptor file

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


# The roles info labels read; a character names the body of each role it has.
ROLES = {
    "pelvis": "the hips' body, whose height and position labels read",
    "chest": "the upper trunk, whose tilt TorsoUpright reads",
    "head": "the head (or the body carrying it)",
    "left_hand": "the left hand (or the body carrying it)",
    "right_hand": "the right hand",
    "left_foot": "the left foot",
    "right_foot": "the right foot",
    "left_upper_arm": "the left upper arm",
    "left_forearm": "the left forearm",
    "right_upper_arm": "the right upper arm",
    "right_forearm": "the right forearm",
}


def mirror_sign(axis_left, axis_right) -> int | None:
    """+1 or -1: the sign under the sagittal mirror of a right DoF about
    ``axis_right`` twinned with a left one about ``axis_left`` (the same axis for a
    DoF on the midline); None when the axes are not mirror images, up to sign."""
    a = np.asarray(axis_left, float)
    b = np.asarray(axis_right, float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    image = -MIRROR @ a
    if np.allclose(image, b, atol=1e-6):
        return 1
    if np.allclose(image, -b, atol=1e-6):
        return -1
    return None


def is_descriptor_path(ref: str) -> bool:
    return ref.endswith(DESCRIPTOR_SUFFIXES)


def get(name: str) -> Character:
    """The bundled character called ``name``."""
    if name not in BUNDLED:
        raise KeyError(name)
    return _bundled(name)


@functools.cache
def _bundled(name: str) -> Character:
    from anima.characters import descriptor

    return descriptor.load(HERE / BUNDLED[name])


def resolve(ref: str, base_dir: Path | str = Path(".")) -> Character:
    """The character ``ref`` names: a bundled name, or a descriptor file relative to
    ``base_dir``. Raises DescriptorError (a one-line user mistake)."""
    from anima.characters import descriptor

    if not is_descriptor_path(ref):
        if ref not in BUNDLED:
            raise descriptor.DescriptorError(
                f"unknown character {ref!r} (known: {', '.join(BUNDLED)}); "
                "or name a descriptor file (.yaml)")
        return get(ref)
    path = Path(ref) if Path(ref).is_absolute() else Path(base_dir) / ref
    return descriptor.load_cached(path.resolve())
