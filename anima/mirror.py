"""Mirror symmetry: the sagittal mirror of observations and actions (phase-free).

The mirror of a state reflects the world through the x-z plane (y -> -y) and swaps
each left body, DoF and joint with its right twin. A policy is mirror-symmetric when
the mirror of a state gets the mirror of the action; the learner makes it so in
expectation (mirrored copies of each minibatch, and/or a loss on the policy mean,
:mod:`anima.ppo.losses`), with every output still free — unlike the S / A symmetry
constraints of :mod:`anima.symmetry`, which tie outputs together.

Both mirrors are signed permutations, built here from the character descriptor (its
limb pairs and mirror signs) and the spec's real-time items (each label declares how
it mirrors, :class:`anima.labels.Label`):

- a body's twin is the body at the same place in its pair's other subtree (bodies
  under no pair are their own twins); per body, the position and linear velocity in
  the heading frame mirror as (x, -y, z), the orientation's first column as
  (x, -y, z) and its second as (-x, y, -z) (R -> M R M), the angular velocity, a
  pseudovector, as (-x, y, -z); contact is unchanged;
- heading: cos unchanged, sin negated;
- a DoF's PD-target action goes to its twin's slot times its mirror sign, a joint's
  strength to its twin's slot; the symmetry-reduced action mirrors through the
  layout (reduce . mirror . expand), which is again a signed permutation.

:func:`check` refuses (one line) a character whose body frames are not mirror images
at its reference pose, or a spec whose real-time items have no mirror among them.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from anima import labels as labels_lib
from anima import observations, symmetry
from anima.characters import MIRROR, Character
from anima.characters.descriptor import subtree_ids
from anima.ppo.losses import Mirror

# sign of each per-body observation under the mirror, in observations.PER_BODY order
BODY_SIGNS = np.array([1, -1, 1,  1, -1, 1,  -1, 1, -1,  1, -1, 1,  -1, 1, -1,  1], np.float32)
POSITION_SIGNS = np.array([1, -1, 1], np.float32)
GEOMETRY_TOL = 1e-3  # m and rotation-matrix entries, at the reference pose


class MirrorError(ValueError):
    """A character or spec that cannot be mirrored: ``rule``, one line, about the spec
    field at ``where`` (``("mirror",)`` where the character is at fault)."""

    def __init__(self, rule: str, where: tuple = ("mirror",)):
        super().__init__(rule)
        self.rule, self.where = rule, where


@dataclasses.dataclass(frozen=True)
class SignedPermutation:
    """y = x[..., index] * sign."""

    index: np.ndarray  # int32 [N]
    sign: np.ndarray   # float32 [N]

    def __call__(self, x):
        return x[..., self.index] * self.sign

    def is_involution(self) -> bool:
        return bool(np.array_equal(self.index[self.index], np.arange(self.index.size))
                    and np.all(self.sign[self.index] * self.sign == 1))


@dataclasses.dataclass(frozen=True)
class CharacterMirror:
    """A character's twins: indices into its bodies, DoFs and joints."""

    body: np.ndarray   # int [NB]
    dof: np.ndarray    # int [ND]
    dof_sign: np.ndarray  # float [ND] the DoF's mirror sign
    joint: np.ndarray  # int [J]


def _twin(n: int, pairs) -> np.ndarray:
    out = np.arange(n)
    for a, b in pairs:
        out[a], out[b] = b, a
    return out


def of_character(char: Character) -> CharacterMirror:
    """The twins of ``char``'s bodies, DoFs and joints; MirrorError where they fail to mirror."""
    # keyed on what the mirror reads (a Character holds dicts: it is not hashable)
    key = (char.mjcf, char.root, char.bodies, char.joints, tuple(sorted(char.limb_pairs.items())))
    if key not in _CACHE:
        _CACHE[key] = _twins(char)
    return _CACHE[key]


_CACHE: dict[tuple, CharacterMirror] = {}


def _twins(char: Character) -> CharacterMirror:
    model = mujoco.MjModel.from_xml_path(str(char.mjcf))
    ids = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(model.nbody)}
    body_pairs, dof_pairs, joint_pairs = [], [], []
    joints = [j.name for j in char.joints]
    dofs = list(char.dof_names)
    for pair, (left, right) in char.limb_pairs.items():
        under = [subtree_ids(model, ids[b]) for b in (left, right)]
        shape = [[_depth(model, b, ids[top]) for b in tree] for tree, top in zip(under, (left, right))]
        if shape[0] != shape[1]:
            raise MirrorError(f"limb pair {pair}: {left} and {right} carry different body trees")
        names = [[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in tree]
                 for tree in under]
        body_pairs += [(char.bodies.index(a), char.bodies.index(b)) for a, b in zip(*names)]
        for a, b in zip(*names):
            if (a in joints) != (b in joints):
                raise MirrorError(f"limb pair {pair}: {a} is actuated but its twin {b} is not")
            if a in joints:
                joint_pairs.append((joints.index(a), joints.index(b)))
                ja, jb = char.joint(a), char.joint(b)
                if len(ja.dofs) != len(jb.dofs):
                    raise MirrorError(f"limb pair {pair}: {a} and {b} have different DoF counts")
                dof_pairs += [(dofs.index(x.name), dofs.index(y.name))
                              for x, y in zip(ja.dofs, jb.dofs)]
    cm = CharacterMirror(body=_twin(len(char.bodies), body_pairs),
                         dof=_twin(char.n_dof, dof_pairs),
                         dof_sign=np.array([d.mirror for d in char.dofs], np.float32),
                         joint=_twin(len(char.joints), joint_pairs))
    _check_ranges(char, cm)
    _check_geometry(model, char, cm, ids)
    return cm


def _depth(model: mujoco.MjModel, body: int, root: int) -> int:
    """How many bodies down from ``root`` ``body`` hangs (a subtree's shape, body by body)."""
    depth = 0
    while body != root:
        body, depth = model.body_parentid[body], depth + 1
    return depth


def _check_ranges(char: Character, cm: CharacterMirror) -> None:
    """Normalized actions mirror by sign only where the twin's range is the mirrored range."""
    for i, d in enumerate(char.dofs):
        twin = char.dofs[cm.dof[i]]
        mirrored = sorted(d.mirror * np.asarray(d.range_deg))
        if not np.allclose(mirrored, twin.range_deg, atol=1e-6):
            raise MirrorError(f"DoF {d.name}: its range {list(d.range_deg)} mirrored is "
                              f"{mirrored}, but {twin.name}'s is {list(twin.range_deg)}")


def _check_geometry(model: mujoco.MjModel, char: Character, cm: CharacterMirror, ids) -> None:
    """At the MJCF's reference pose, each body's frame is its twin's mirrored."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bid = np.array([ids[b] for b in char.bodies])
    root = data.xpos[ids[char.root]]
    rel = data.xpos[bid] - root
    mats = data.xmat[bid].reshape(-1, 3, 3)
    for i, name in enumerate(char.bodies):
        t = cm.body[i]
        if not np.allclose(MIRROR @ rel[t], rel[i], atol=GEOMETRY_TOL):
            raise MirrorError(f"body {name} is not at the mirror image of {char.bodies[t]} "
                              "in the MJCF's reference pose")
        if not np.allclose(MIRROR @ mats[t] @ MIRROR, mats[i], atol=GEOMETRY_TOL):
            raise MirrorError(f"body {name}'s frame is not the mirror image of "
                              f"{char.bodies[t]}'s in the MJCF's reference pose")


def actions(char: Character, layout: symmetry.ActionLayout) -> SignedPermutation:
    """The mirror of the policy's (symmetry-reduced) actions."""
    cm = of_character(char)
    nd = char.n_dof
    full_index = np.concatenate([cm.dof, nd + cm.joint])
    full_sign = np.concatenate([cm.dof_sign, np.ones(len(char.joints), np.float32)])
    expand = np.zeros((layout.full_dim, layout.dim))
    expand[np.arange(layout.full_dim), layout.index] = layout.sign
    mirror_full = np.zeros((layout.full_dim, layout.full_dim))
    mirror_full[np.arange(layout.full_dim), full_index] = full_sign
    keep = [layout.full_names.index(n) for n in layout.names]
    reduced = (mirror_full @ expand)[keep]  # [A, A]: reduced -> mirrored reduced
    return _as_signed_permutation(reduced, "the symmetry-reduced actions")


def _as_signed_permutation(matrix: np.ndarray, what: str) -> SignedPermutation:
    nonzero = np.abs(matrix) > 1e-9
    if not (np.all(nonzero.sum(1) == 1) and np.allclose(np.abs(matrix[nonzero]), 1.0)):
        raise MirrorError(f"{what} do not mirror to one another")
    index = np.argmax(nonzero, 1).astype(np.int32)
    return SignedPermutation(index, matrix[np.arange(len(index)), index].astype(np.float32))


def observations_of(spec) -> SignedPermutation:
    """The mirror of ``spec``'s observation vectors (layout: :mod:`anima.observations`)."""
    char = spec.character_desc
    cm = of_character(char)
    per = len(observations.PER_BODY)
    index = [cm.body[b] * per + k for b in range(len(char.bodies)) for k in range(per)]
    sign = list(np.tile(BODY_SIGNS, len(char.bodies)))
    base = len(index)
    index += [base, base + 1, base + 2]  # pelvis height, heading cos, heading sin
    sign += [1.0, 1.0, -1.0]
    scalars = [i.label for i in spec.realtime_info]
    positions = [p.label for p in spec.realtime_positions]
    start = base + 3
    for k, name in enumerate(scalars):
        twin, s = _label_twin(name, scalars, "realtime_info")
        index += [start + 2 * twin, start + 2 * twin + 1]
        sign += [s, s]
    start += 2 * len(scalars)
    for k, name in enumerate(positions):
        twin, _ = _label_twin(name, positions, "realtime_positions")
        index += [start + 6 * twin + c for c in range(6)]
        sign += list(np.tile(POSITION_SIGNS, 2))
    return SignedPermutation(np.array(index, np.int32), np.array(sign, np.float32))


def _label_twin(name: str, items: list[str], section: str) -> tuple[int, float]:
    """(index in ``items`` of the item ``name`` mirrors to, sign of its value)."""
    rule = labels_lib.get(name).mirror
    at = (section, items.index(name), "label")
    if rule is None:
        raise MirrorError(f"mirror: label {name} does not declare how it mirrors "
                          "(@label(..., mirror='even' | 'odd' | '<twin label>'))", at)
    if rule in ("even", "odd"):
        return items.index(name), (1.0 if rule == "even" else -1.0)
    if rule not in items:
        raise MirrorError(f"mirror: {name} mirrors to {rule}, which must be in {section} too", at)
    return items.index(rule), 1.0


def _permutations(spec) -> tuple[SignedPermutation, SignedPermutation]:
    char = spec.character_desc
    return observations_of(spec), actions(char, symmetry.layout(char, spec.symmetry))


def for_learner(spec) -> Mirror | None:
    """The learner's mirror for ``spec`` as its ``mirror:`` section says; None when off."""
    if spec.mirror is None:
        return None
    obs, act = _permutations(spec)
    return Mirror(obs_index=obs.index, obs_sign=obs.sign, act_index=act.index,
                  act_sign=act.sign, augment=spec.mirror.augment, loss_weight=spec.mirror.loss)


def check(spec) -> None:
    """MirrorError (one line) unless ``spec``'s observations and actions mirror."""
    _permutations(spec)
