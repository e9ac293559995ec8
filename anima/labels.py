"""The label registry: the one place that knows how to read a quantity.

Every label is one decorated function of a :class:`Frame` (the batched,
derived view of the simulation at one control step) returning float32 [B] for
a scalar or [B, 3] for a position. Rewards, observations, targets, evaluation
and the studio all read quantities through here. A user module named in a
spec's ``plugins:`` adds labels with the same decorator, without touching Anima::

    from anima.labels import label

    @label(unit="m", description="Height of the left hand above the right",
           roles=("left_hand", "right_hand"))
    def HandHeightDiff(f):
        return f.pos("left_hand")[:, 2] - f.pos("right_hand")[:, 2]

A label reads bodies by *role* (``f.pos("left_hand")``), never by a character's
body names, and states the roles it needs: a spec naming it on a character
without them is refused in one line (:mod:`anima.characters` lists the roles).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Callable, Literal, Sequence

Kind = Literal["scalar", "position"]


@dataclasses.dataclass(frozen=True)
class Label:
    name: str
    kind: Kind
    unit: str
    description: str
    fn: Callable = dataclasses.field(repr=False, compare=False)
    roles: tuple[str, ...] = ()  # the character roles it reads
    # how the label reads on the mirrored state (y -> -y, left <-> right): "even" (the
    # same value; a position: the mirrored point), "odd" (the value negated), the name
    # of its left/right twin, or None (not declared: the spec's `mirror:` refuses it)
    mirror: str | None = None


REGISTRY: dict[str, Label] = {}
BUILT_IN: frozenset[str] = frozenset()  # Anima's own labels, set once they are registered


class PluginError(ValueError):
    """A plugin module could not be loaded."""


def label(name: str | None = None, *, kind: Kind = "scalar", unit: str = "",
          description: str | None = None, roles: Sequence[str] = (),
          mirror: str | None = None) -> Callable:
    """Register the decorated function as the info label ``name`` (default: its name),
    reading the character roles ``roles``; ``mirror`` says how it reads on the mirrored
    state (see :class:`Label`)."""
    if kind not in ("scalar", "position"):
        raise ValueError(f"label kind must be 'scalar' or 'position' (got {kind!r})")

    def register(fn: Callable) -> Callable:
        key = name or fn.__name__
        if key in BUILT_IN:
            raise ValueError(f"label {key!r} is built in: give the plugin's label another name")
        doc = description if description is not None else (fn.__doc__ or "").strip()
        REGISTRY[key] = Label(key, kind, unit, doc.splitlines()[0] if doc else "", fn,
                              tuple(roles), mirror)
        return fn

    return register


def get(name: str) -> Label:
    return REGISTRY[name]


def load_plugins(plugins: Sequence[str], base_dir: Path) -> None:
    """Import each plugin: a ``.py`` path (relative to ``base_dir``) or a module name.

    A file is imported once per content: an edited plugin is read again, and one that
    failed fails again (it is not left half-imported in ``sys.modules``)."""
    for ref in plugins:
        path = (base_dir / ref) if not Path(ref).is_absolute() else Path(ref)
        try:
            if ref.endswith(".py"):
                _import_file(path)
            else:
                importlib.import_module(ref)
        except PluginError:
            raise
        except Exception as exc:  # a user's module: report, never a traceback
            raise PluginError(f"could not load {ref!r}: {type(exc).__name__}: {exc}") from exc


def _import_file(path: Path) -> None:
    if not path.is_file():
        raise PluginError(f"no such file {str(path)!r}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    mod_name = f"anima_plugin_{path.stem}_{digest}"
    if mod_name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(mod_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[mod_name]
        raise


# --------------------------------------------------------------------------
# The frame: what a label reads


@dataclasses.dataclass(frozen=True)
class Frame:
    """The character's state at one control step, batched over B simulations.

    Arrays are float32, bodies in the character descriptor's order (NB bodies),
    DoFs in its DoF order (ND), actions full-size (NA = ND + joints), world frame.
    """

    xpos: "jax.Array"         # [B, NB, 3] body origins
    xquat: "jax.Array"        # [B, NB, 4] body orientations (w, x, y, z)
    xipos: "jax.Array"        # [B, NB, 3] body centres of mass
    linvel: "jax.Array"       # [B, NB, 3] linear velocity of each body origin
    angvel: "jax.Array"       # [B, NB, 3] angular velocity of each body
    com: "jax.Array"          # [B, 3] centre of mass of the character
    com_vel: "jax.Array"      # [B, 3] velocity of the centre of mass
    contact: "jax.Array"      # [B, NB] 1 where the body touches the ground
    q: "jax.Array"            # [B, ND] joint angles, rad
    qd: "jax.Array"           # [B, ND] joint velocities, rad/s
    torque: "jax.Array"       # [B, ND] actuator torques, N·m
    action: "jax.Array"       # [B, NA] the action applied, normalized
    prev_action: "jax.Array"  # [B, NA] the action before it
    names: tuple[str, ...] = ()  # static: body names along the NB axis
    roles: tuple[tuple[str, str], ...] = ()  # static: (role, body name) pairs

    def b(self, role: str) -> int:
        """Index along the NB axis of the body with role ``role``."""
        return self.names.index(dict(self.roles)[role])

    def pos(self, role: str) -> "jax.Array":
        return self.xpos[:, self.b(role)]


def _register_frame() -> None:
    import jax

    jax.tree_util.register_dataclass(
        Frame,
        data_fields=[f.name for f in dataclasses.fields(Frame) if f.name not in ("names", "roles")],
        meta_fields=["names", "roles"],
    )


_register_frame()


def read(name: str, frame: Frame) -> "jax.Array":
    """The value of label ``name`` in ``frame``: [B] for a scalar, [B, 3] for a position."""
    return REGISTRY[name].fn(frame)


# A record name ``contact:<body>`` reads one body's ground contact (0 or 1): the
# gait metrics of a character whose feet have no roles (four feet, say).
CONTACT_PREFIX = "contact:"


def contact_record(body: str) -> str:
    return CONTACT_PREFIX + body


def read_record(name: str, frame: Frame) -> "jax.Array":
    """A label's value, or a ``contact:<body>`` record's, in ``frame``."""
    if name.startswith(CONTACT_PREFIX):
        return frame.contact[:, frame.names.index(name.removeprefix(CONTACT_PREFIX))]
    return read(name, frame)


def record_kind(name: str) -> Kind:
    return "scalar" if name.startswith(CONTACT_PREFIX) else REGISTRY[name].kind


# --------------------------------------------------------------------------
# Built-in labels (the seed's Figure 29, and a few more)

import jax.numpy as jnp  # noqa: E402


def _feet_mid(f: Frame) -> "jax.Array":
    return 0.5 * (f.pos("left_foot") + f.pos("right_foot"))


def _up_axis(quat: "jax.Array") -> "jax.Array":
    """The body's z axis in the world, [..., 3], from (w, x, y, z) quaternions."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return jnp.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)


@label(unit="m/s", description="Forward (world x) velocity of the centre of mass", mirror="even")
def CoMVelX(f):
    return f.com_vel[:, 0]


@label(unit="m/s", description="Lateral (world y) velocity of the centre of mass", mirror="odd")
def CoMVelY(f):
    return f.com_vel[:, 1]


@label(unit="m/s", description="Horizontal speed of the centre of mass", mirror="even")
def CoMSpeed(f):
    return jnp.linalg.norm(f.com_vel[:, :2], axis=-1)


@label(unit="m", description="Height of the centre of mass", mirror="even")
def CoMHeight(f):
    return f.com[:, 2]


@label(unit="m", description="Height of the head", roles=("head",), mirror="even")
def HeadHeight(f):
    return f.pos("head")[:, 2]


@label(unit="m", description="Height of the head above the mean height of the feet",
       roles=("head", "left_foot", "right_foot"), mirror="even")
def HeadHeightRelFeet(f):
    return f.pos("head")[:, 2] - _feet_mid(f)[:, 2]


@label(unit="m", description="Height of the pelvis", roles=("pelvis",), mirror="even")
def PelvisHeight(f):
    return f.pos("pelvis")[:, 2]


@label(unit="m", description="Height of the left hand", roles=("left_hand",), mirror="RightHandHeight")
def LeftHandHeight(f):
    return f.pos("left_hand")[:, 2]


@label(unit="m", description="Height of the right hand", roles=("right_hand",), mirror="LeftHandHeight")
def RightHandHeight(f):
    return f.pos("right_hand")[:, 2]


@label(unit="m/s", description="Speed of the left hand", roles=("left_hand",), mirror="RightHandSpeed")
def LeftHandSpeed(f):
    return jnp.linalg.norm(f.linvel[:, f.b("left_hand")], axis=-1)


@label(unit="m/s", description="Speed of the right hand", roles=("right_hand",), mirror="LeftHandSpeed")
def RightHandSpeed(f):
    return jnp.linalg.norm(f.linvel[:, f.b("right_hand")], axis=-1)


@label(unit="rad/s", description="Sum over all bodies of the magnitude of the angular velocity", mirror="even")
def AngVelSumMag(f):
    return jnp.linalg.norm(f.angvel, axis=-1).sum(-1)


@label(unit="rad/s", description="Sum of the angular speeds of both upper arms and forearms",
       roles=("left_upper_arm", "left_forearm", "right_upper_arm", "right_forearm"), mirror="even")
def ArmAngVelSumMag(f):
    idx = [f.b(n) for n in ("left_upper_arm", "left_forearm", "right_upper_arm", "right_forearm")]
    return jnp.linalg.norm(f.angvel[:, jnp.array(idx)], axis=-1).sum(-1)


@label(unit="m", description="Horizontal distance from the centre of mass to the feet's midpoint",
       roles=("left_foot", "right_foot"), mirror="even")
def CoMHorDistToFeet(f):
    return jnp.linalg.norm((f.com - _feet_mid(f))[:, :2], axis=-1)


@label(unit="", description="Cosine of the chest's tilt from vertical (1 upright, 0 lying)",
       roles=("chest",), mirror="even")
def TorsoUpright(f):
    return _up_axis(f.xquat[:, f.b("chest")])[:, 2]


@label(unit="W", description="Sum over joints of |torque x joint velocity|", mirror="even")
def JointPower(f):
    return jnp.abs(f.torque * f.qd).sum(-1)


@label(unit="1/step", description="Root-mean-square change of the normalized action since the last step", mirror="even")
def ActionRate(f):
    return jnp.sqrt(jnp.mean(jnp.square(f.action - f.prev_action), axis=-1))


@label(unit="", description="1 while the left foot touches the ground, else 0",
       roles=("left_foot",), mirror="RightFootContact")
def LeftFootContact(f):
    return f.contact[:, f.b("left_foot")]


@label(unit="", description="1 while the right foot touches the ground, else 0",
       roles=("right_foot",), mirror="LeftFootContact")
def RightFootContact(f):
    return f.contact[:, f.b("right_foot")]


def _position(name: str, role: str, description: str, mirror: str = "even") -> None:
    label(name, kind="position", unit="m", description=description,
          roles=(role,), mirror=mirror)(lambda f: f.pos(role))


@label(kind="position", unit="m", description="Centre of mass", mirror="even")
def CoM(f):
    return f.com


_position("Pelvis", "pelvis", "Position of the pelvis")
_position("Head", "head", "Position of the head")
_position("LeftHand", "left_hand", "Position of the left hand", "RightHand")
_position("RightHand", "right_hand", "Position of the right hand", "LeftHand")
_position("LeftFoot", "left_foot", "Position of the left foot", "RightFoot")
_position("RightFoot", "right_foot", "Position of the right foot", "LeftFoot")


BUILT_IN = frozenset(REGISTRY)

