"""Symmetry constraints: action-space reduction and expansion (seed §4.6).

The full action is every DoF's target (in descriptor order) followed by every
joint's strength. For a limb pair set to S or A the right joint's action
dimensions are removed from the policy output and computed from the left
joint's: S gives the mirror image (right = mirror · left), A the negated
mirror image (right = −mirror · left), per DoF with the descriptor's mirror
sign. The pair's strengths are shared (right = left) either way.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np

from anima.characters import Character

MODES = ("S", "A", "none")


@dataclasses.dataclass(frozen=True)
class ActionLayout:
    """How a reduced action expands to the full one: full = reduced[:, index] * sign."""

    names: tuple[str, ...]       # [A] the policy's action slots
    full_names: tuple[str, ...]  # [NA] the character's full action slots
    index: np.ndarray            # int32 [NA] slot of `names` each full slot reads
    sign: np.ndarray             # float32 [NA] +1 or -1

    @property
    def dim(self) -> int:
        return len(self.names)

    @property
    def full_dim(self) -> int:
        return len(self.full_names)

    def expand(self, action):
        """Reduced actions [..., A] (numpy or jax) -> full actions [..., NA]."""
        return action[..., self.index] * self.sign

    def reduce(self, full):
        """The inverse on the image: full actions [..., NA] -> reduced [..., A]."""
        keep = np.array([self.full_names.index(n) for n in self.names])
        return full[..., keep]


def full_names(character: Character) -> tuple[str, ...]:
    return tuple(character.dof_names) + tuple(f"{j.name}_strength" for j in character.joints)


def layout(character: Character, symmetry: Mapping[str, str] | None = None) -> ActionLayout:
    """The action layout for ``symmetry`` (pair name -> 'S' | 'A' | 'none')."""
    symmetry = dict(symmetry or {})
    names = full_names(character)
    source = list(range(len(names)))  # full slot -> full slot it copies
    sign = [1.0] * len(names)
    slot = {n: i for i, n in enumerate(names)}
    for pair, mode in symmetry.items():
        if pair not in character.limb_pairs:
            raise ValueError(f"unknown limb pair {pair!r}")
        if mode not in MODES:
            raise ValueError(f"symmetry.{pair}: must be S, A or none (got {mode!r})")
        if mode == "none":
            continue
        left, right = (character.joint(n) for n in character.limb_pairs[pair])
        for dl, dr in zip(left.dofs, right.dofs, strict=True):
            source[slot[dr.name]] = slot[dl.name]
            sign[slot[dr.name]] = dl.mirror * (1.0 if mode == "S" else -1.0)
        source[slot[f"{right.name}_strength"]] = slot[f"{left.name}_strength"]
    kept = [i for i in range(len(names)) if source[i] == i]
    reduced_of = {full: k for k, full in enumerate(kept)}
    return ActionLayout(
        names=tuple(names[i] for i in kept),
        full_names=names,
        index=np.array([reduced_of[source[i]] for i in range(len(names))], np.int32),
        sign=np.array(sign, np.float32),
    )
