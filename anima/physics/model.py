"""Compile a character into a scene: the MuJoCo model and its index layout.

:func:`build` loads the character's MJCF with ``mujoco.MjSpec``, adds the scene
(:mod:`anima.scenes`), adds the locks (seed §4.7.1), compiles, and
computes the initial state: the initial pose applied, the character lifted so
its lowest point touches the ground, the lock phantoms placed.

Locks keep a body, relative to the world, at its initial rotation and/or the
initial position of its origin. A *translation* lock is a ``connect`` equality
from the body (at its origin) to that world point. A *rotation* lock is a
``weld`` from a phantom body to the locked body, with relpose = the body's
initial orientation; the phantom hangs from the world by three slide joints
(tiny mass, no geoms, gravity compensated), so it follows the body's
translation but cannot turn. Both at once are one ``weld`` to the world.
Cheaper equivalents are used where a parent's locks already hold part of the
pose (see :func:`_plan_locks`): a rotation lock under a rotation-locked parent
freezes the body's joints (``joint`` equalities at the initial angles), and a
body under a fully locked parent has its origin held already. Only locked
bodies get equalities and phantoms, so an unlocked spec pays nothing.

The initial state is the keyframe ``init`` (and ``Layout.qpos0``); the model's
own ``qpos0`` stays the joints' reference configuration (MuJoCo measures hinge
and slide displacements from it), so ``mj_resetData`` does *not* restore the
initial state: reset to the keyframe instead.
"""

from __future__ import annotations

import dataclasses
from typing import Iterable, Mapping

import mujoco
import numpy as np

from anima import scenes
from anima.characters import Character

LOCK_KINDS = ("rotation", "translation")
CONTACT_FOUND = 1  # a contact sensor's data: 1 while any contact is found
PHANTOM_MASS = 1e-3  # kg
PHANTOM_PREFIX = "phantom_"
# Lock constraints: near-hard (impedance 0.9999, MuJoCo's maximum) and deadbeat:
# time constant 2·sim_dt (the smallest MuJoCo accepts) with damping ratio 0.5,
# i.e. stiffness 1/sim_dt² and damping 1/sim_dt, so a violation is corrected in
# about one step. What remains comes from implicitfast's implicit actuator
# damping, applied after the constraint solve: under random full-strength
# actions a rotation lock yields about 1° at worst (2° where locks chain), a
# translation lock 3 mm; at rest, under 0.01°.
LOCK_DAMPRATIO = 0.5
LOCK_SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2.0]
# A lock of strength s in (0, 1) (a fading lock, anima.train.fade) keeps the reference
# above (solref, and solimp's dmax, from which MuJoCo derives the reference's stiffness
# and damping) and lowers the impedance to d = s·0.9999 (solimp's dmin, with a width no
# violation reaches, so d stays there): MuJoCo's constraint then gives the acceleration
# (1 - d)·a_free + d·a_ref along the lock, the free motion blended with the locked one.
# Held still under a steady load, the body yields about (1 - d)/d² times as far as a
# full lock lets it (a spring whose stiffness falls roughly as s²/(1 - s)). At s = 1 the
# solimp is LOCK_SOLIMP exactly (the lock as built); at s = 0 the lock's equalities are
# inactive (MuJoCo's eq_active): no lock at all.
LOCK_FADE_WIDTH = 1e6  # m or rad: solimp width of a fading lock (dmin throughout)


def lock_solimp(strength: float) -> np.ndarray:
    """(5,) the solimp of every lock equality at ``strength`` in [0, 1] (see above)."""
    s = float(np.clip(strength, 0.0, 1.0))
    if s >= 1.0:
        return np.array(LOCK_SOLIMP, float)
    dmax = LOCK_SOLIMP[1]
    return np.array([max(s * dmax, mujoco.mjMINIMP), dmax, LOCK_FADE_WIDTH,
                     LOCK_SOLIMP[3], LOCK_SOLIMP[4]], float)


def lock_equalities(layout: "Layout") -> np.ndarray:
    """(n,) int, the ids of every lock equality of the model ``layout`` describes."""
    ids = sorted({int(e) for eqs in layout.equality_ids.values() for e in eqs})
    return np.array(ids, np.int32)


@dataclasses.dataclass(frozen=True, eq=False)
class Layout:
    """Indices into the compiled model; character parts in descriptor order
    (bodies in ``Character.bodies`` order, DoFs in ``Character.dofs`` order,
    joints in ``Character.joints`` order)."""

    nq: int
    nv: int
    nu: int
    nbody: int  # model.nbody: world, character, static scene bodies, phantoms
    nsensordata: int
    body_ids: np.ndarray      # (NB,) int, MuJoCo body id of each character body
    body_mass: np.ndarray     # (NB,)
    total_mass: float
    dof_qpos_adr: np.ndarray  # (ND,) int, qpos address of each DoF's hinge
    dof_qvel_adr: np.ndarray  # (ND,) int
    dof_range: np.ndarray     # (ND, 2) radians
    actuator_ids: np.ndarray  # (ND,) int, the position actuator of each DoF
    dof_joint: np.ndarray     # (ND,) int, index of the Joint each DoF belongs to
    torque_limit: np.ndarray  # (NJ,) N·m at strength 1
    root_qpos_adr: int        # the root's freejoint: pos (3) then quat (4, w first)
    root_qvel_adr: int        # linear velocity (3, world) then angular (3, local)
    contact_adr: np.ndarray   # (NB,) int, sensordata address of each body's contact sensor
    com_vel_adr: int          # sensordata address of the CoM velocity (3,)
    ground_ok: np.ndarray     # (NB,) bool, bodies allowed to touch the ground
    qpos0: np.ndarray         # (nq,) initial state
    qvel0: np.ndarray         # (nv,) zeros
    locked: dict[str, tuple[str, ...]]  # body -> lock kinds as built
    sim_dt: float = 0.005
    scene: str = "flat"
    scene_features: dict = dataclasses.field(default_factory=dict)
    phantom_ids: dict = dataclasses.field(default_factory=dict)   # body -> phantom body id
    equality_ids: dict = dataclasses.field(default_factory=dict)  # (body, kind) -> equality id


def _check_pose(character: Character, pose_deg: Mapping[str, float] | None) -> dict[str, float]:
    pose = dict(pose_deg or {})
    known = set(character.dof_names)
    unknown = sorted(set(pose) - known)
    if unknown:
        raise ValueError(f"initial pose names unknown DoF(s) {', '.join(map(repr, unknown))} of "
                         f"character {character.name!r}; DoFs: {', '.join(character.dof_names)}")
    for k, v in pose.items():
        if not np.isfinite(float(v)):
            raise ValueError(f"initial pose angle {k!r} must be finite (got {v!r})")
    return {k: float(v) for k, v in pose.items()}


def _check_locks(character: Character, locks) -> dict[str, tuple[str, ...]]:
    out: dict[str, tuple[str, ...]] = {}
    for body, kinds in dict(locks or {}).items():
        if body not in character.bodies:
            raise ValueError(f"lock names unknown body {body!r} of character {character.name!r}; "
                             f"bodies: {', '.join(character.bodies)}")
        if isinstance(kinds, str):
            kinds = (kinds,)
        kinds = tuple(kinds)
        bad = [k for k in kinds if k not in LOCK_KINDS]
        if bad:
            raise ValueError(f"lock of body {body!r}: unknown kind(s) {bad}; kinds: rotation, translation")
        kinds = tuple(k for k in LOCK_KINDS if k in kinds)
        if kinds:
            out[body] = kinds
    return out


def geom_low_points(m: mujoco.MjModel, d: mujoco.MjData, geom_ids) -> np.ndarray:
    """(n, 3): candidate lowest surface points of the given geoms, world frame:
    box corners, capsule/cylinder end points lowered by the radius, sphere bottoms;
    for other shapes the bounding sphere's bottom."""
    pts = []
    for g in geom_ids:
        c = d.geom_xpos[g]
        R = d.geom_xmat[g].reshape(3, 3)
        s = m.geom_size[g]
        t = int(m.geom_type[g])
        if t == mujoco.mjtGeom.mjGEOM_BOX:
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        pts.append(c + R @ (s * np.array([sx, sy, sz])))
        elif t in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            for sz in (-1, 1):
                p = c + R @ np.array([0.0, 0.0, sz * s[1]])
                if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    p = p - np.array([0.0, 0.0, s[0]])
                else:  # lowest rim point of the end disc
                    axis = R[:, 2]
                    down = np.array([0.0, 0.0, -1.0]) - axis * (-axis[2])
                    n = np.linalg.norm(down)
                    if n > 1e-9:
                        p = p + s[0] * down / n
                pts.append(p)
        elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
            pts.append(c - np.array([0.0, 0.0, s[0]]))
        else:
            pts.append(c - np.array([0.0, 0.0, m.geom_rbound[g]]))
    return np.array(pts)


def character_geoms(m: mujoco.MjModel, body_ids) -> np.ndarray:
    """Ids of the geoms of the given bodies."""
    return np.flatnonzero(np.isin(m.geom_bodyid, np.asarray(body_ids)))


def build(character: Character, *, scene: str = "flat", scene_options: Mapping | None = None,
          pose_deg: Mapping[str, float] | None = None,
          locks: Mapping[str, Iterable[str]] | None = None,
          sim_dt: float = 0.005, root_xy=(0.0, 0.0)) -> tuple[mujoco.MjModel, Layout]:
    """Compile ``character`` into ``scene``; return the model and its :class:`Layout`.

    pose_deg: DoF name -> degrees (missing DoFs 0, values clipped to the range).
    locks: body -> kinds, a subset of ("rotation", "translation").
    """
    _, m, layout = compose(character, scene=scene, scene_options=scene_options, pose_deg=pose_deg,
                           locks=locks, sim_dt=sim_dt, root_xy=root_xy)
    return m, layout


def compose(character: Character, *, scene: str = "flat", scene_options: Mapping | None = None,
            pose_deg: Mapping[str, float] | None = None,
            locks: Mapping[str, Iterable[str]] | None = None,
            sim_dt: float = 0.005, root_xy=(0.0, 0.0)
            ) -> tuple[mujoco.MjSpec, mujoco.MjModel, Layout]:
    """:func:`build`, with the compiled ``MjSpec`` too (to write the model as MJCF). The
    model differs from the spec's compilation in the connect locks' world anchors
    (``eq_data[3:6]``), set after compiling: MJCF cannot state them."""
    if not (np.isfinite(sim_dt) and sim_dt > 0):
        raise ValueError(f"sim_dt must be a positive number of seconds (got {sim_dt!r})")
    if scene not in scenes.SCENES:
        raise ValueError(f"unknown scene {scene!r}; scenes: {', '.join(scenes.SCENES)}")
    pose = _check_pose(character, pose_deg)
    lock_map = _check_locks(character, locks)
    root_xy = np.asarray(root_xy, dtype=float).reshape(2)

    spec = character_spec(character)
    features = scenes.add_scene(spec, scene, scene_options)
    spec.option.timestep = float(sim_dt)

    # first compile: the character in the scene, no locks, to place it
    m0 = spec.compile()
    body_ids = np.array([_id(m0, mujoco.mjtObj.mjOBJ_BODY, b) for b in character.bodies])
    d0 = _placed(m0, character, body_ids, pose, root_xy, features)
    plan = _plan_locks(m0, character, body_ids, lock_map)
    eq_names = _add_locks(spec, m0, d0, character, body_ids, plan, lock_map, sim_dt)
    phantom_pos = [(body, d0.xpos[body_ids[character.bodies.index(body)]].copy())
                   for body, how in plan if how == "phantom"]

    m, qpos0 = _compile_with_initial_state(spec, d0.qpos, m0.nv, phantom_pos)
    _anchor_connects_at_initial_state(m, d0, character, body_ids, plan)
    _check_locks_hold(m, qpos0)
    equality_ids = {key: tuple(_id(m, mujoco.mjtObj.mjOBJ_EQUALITY, n) for n in names)
                    for key, names in eq_names.items()}
    phantom_ids = {body: _id(m, mujoco.mjtObj.mjOBJ_BODY, PHANTOM_PREFIX + body)
                   for body, _ in phantom_pos}
    layout = _layout(m, character, body_ids, qpos0, lock_map, features, sim_dt, scene,
                     phantom_ids, equality_ids)
    return spec, m, layout


def character_spec(character: Character) -> mujoco.MjSpec:
    """The character's MJCF as Anima simulates it, before the scene is added.

    Only the root's subtree stays under the world: the model's own floor, lights,
    props and keyframes go (a scene adds the world). The model's actuators, sensors,
    equality constraints and contact pairs are replaced by Anima's: a PD position
    actuator per DoF (the joint's gains, its torque limit as force range, the DoF's
    range as control range), a contact sensor between each body and the world, and
    the root's centre-of-mass velocity. Every colliding character geom collides
    with the world only (contype 1, conaffinity 0; scene geoms are the reverse).
    Integration is implicitfast, which integrates the PD damping implicitly.
    """
    spec = mujoco.MjSpec.from_file(str(character.mjcf))
    _keep_only_the_character(spec, character.root)
    for kind in (spec.actuators, spec.sensors, spec.equalities, spec.pairs, spec.keys):
        for element in list(kind):
            spec.delete(element)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    to_unit = (lambda deg: deg) if spec.compiler.degree else np.radians
    for joint in character.joints:
        for dof in joint.dofs:
            hinge = spec.joint(dof.name)
            hinge.range = [float(to_unit(v)) for v in dof.range_deg]
            hinge.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            act = spec.add_actuator(name=dof.name, target=dof.name,
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            _clear_actuator_defaults(act)
            act.set_to_position(kp=joint.kp, kv=joint.kv, inheritrange=True)
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-joint.torque_limit, joint.torque_limit]
    for body in character.bodies:
        spec.add_sensor(name=f"contact_{body}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_BODY, objname=body,
                        reftype=mujoco.mjtObj.mjOBJ_BODY, refname="world",
                        intprm=[CONTACT_FOUND, 0, 1])
        for geom in spec.body(body).geoms:
            if geom.contype or geom.conaffinity:
                geom.contype, geom.conaffinity = 1, 0
    spec.add_sensor(name="com_vel", type=mujoco.mjtSensor.mjSENS_SUBTREELINVEL,
                    objtype=mujoco.mjtObj.mjOBJ_BODY, objname=character.root)
    return spec


def _clear_actuator_defaults(act) -> None:
    """Undo what the model's default actuator class set (a gear, a control range,
    dynamics): Anima's actuators are plain PD servos."""
    act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    act.ctrlrange = [0.0, 0.0]
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.dynprm = [1.0] + [0.0] * 9
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _keep_only_the_character(spec: mujoco.MjSpec, root: str) -> None:
    world = spec.worldbody
    for element in [*world.bodies, *world.geoms, *world.sites, *world.lights, *world.cameras]:
        if element.name != root:
            spec.delete(element)


def _placed(m0: mujoco.MjModel, character: Character, body_ids, pose: Mapping[str, float],
            root_xy: np.ndarray, features: Mapping) -> mujoco.MjData:
    """The initial state in ``m0`` (kinematics computed): ``pose`` applied (clipped to
    each DoF's range), the root over ``root_xy``, lowered or lifted so that the
    character's lowest point touches the ground."""
    root_adr = m0.jnt_qposadr[_root_joint(m0, body_ids[0], character)]
    qpos = m0.qpos0.copy()
    for dof in character.dofs:
        j = _id(m0, mujoco.mjtObj.mjOBJ_JOINT, dof.name)
        lo, hi = np.radians(dof.range_deg)
        qpos[m0.jnt_qposadr[j]] = np.clip(np.radians(pose.get(dof.name, 0.0)), lo, hi)
    qpos[root_adr:root_adr + 2] = root_xy
    d0 = mujoco.MjData(m0)
    d0.qpos[:] = qpos
    mujoco.mj_kinematics(m0, d0)
    pts = geom_low_points(m0, d0, character_geoms(m0, body_ids))
    clearance = pts[:, 2] - scenes.ground_height(features, pts[:, 0])
    d0.qpos[root_adr + 2] -= clearance.min()
    mujoco.mj_kinematics(m0, d0)
    return d0


def _add_locks(spec: mujoco.MjSpec, m0: mujoco.MjModel, d0: mujoco.MjData, character: Character,
               body_ids, plan, lock_map, sim_dt: float) -> dict[tuple[str, str], list[str]]:
    """Add the equalities (and phantoms) of ``plan`` to ``spec``, holding each locked
    body where ``d0`` has it; returns (body, kind) -> the names of its equalities."""
    solref = [2.0 * float(sim_dt), LOCK_DAMPRATIO]
    eq_names: dict[tuple[str, str], list[str]] = {(b, k): [] for b, ks in lock_map.items() for k in ks}
    for body, how in plan:
        bid = body_ids[character.bodies.index(body)]
        for kind, name in _LOCK_BUILDERS[how](spec, m0, d0, body, bid, solref):
            eq_names[(body, kind)].append(name)
    return eq_names


def _weld_to_world(spec, m0, d0, body, bid, solref) -> list[tuple[str, str]]:
    """Rotation + translation: one weld to the world; anchor 0 on the body, relpose =
    its initial pose."""
    name = f"lock_both_{body}"
    _add_lock(spec, name, mujoco.mjtEq.mjEQ_WELD, "world", body, relpos=d0.xpos[bid].copy(),
              relquat=d0.xquat[bid].copy(), solref=solref)
    return [("rotation", name), ("translation", name)]


def _connect_to_world(spec, m0, d0, body, bid, solref) -> list[tuple[str, str]]:
    """Translation: the anchor on the body (its origin), then the same point in world
    coordinates."""
    name = f"lock_translation_{body}"
    _add_lock(spec, name, mujoco.mjtEq.mjEQ_CONNECT, body, "world", relpos=d0.xpos[bid].copy(),
              solref=solref)
    return [("translation", name)]


def _weld_to_phantom(spec, m0, d0, body, bid, solref) -> list[tuple[str, str]]:
    """Rotation only: a weld to a phantom body that can translate, not rotate."""
    ph = spec.worldbody.add_body(name=PHANTOM_PREFIX + body)
    ph.mass = PHANTOM_MASS
    ph.ipos = [0.0, 0.0, 0.0]  # stated (the default), or MJCF written from the spec drops the inertia
    ph.inertia = [1e-6, 1e-6, 1e-6]
    ph.explicitinertial = True
    ph.gravcomp = 1.0
    for axis, vec in zip("xyz", np.eye(3)):
        ph.add_joint(name=f"{PHANTOM_PREFIX}{body}_{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                     axis=vec.tolist())
    name = f"lock_rotation_{body}"
    _add_lock(spec, name, mujoco.mjtEq.mjEQ_WELD, PHANTOM_PREFIX + body, body,
              relquat=d0.xquat[bid].copy(), solref=solref)
    return [("rotation", name)]


def _freeze_joints(spec, m0, d0, body, bid, solref) -> list[tuple[str, str]]:
    """Rotation under a rotation-locked parent: the body's joints frozen at their
    initial angles (a joint equality q = c0 each)."""
    names = []
    for j in range(m0.body_jntadr[bid], m0.body_jntadr[bid] + m0.body_jntnum[bid]):
        jname = mujoco.mj_id2name(m0, mujoco.mjtObj.mjOBJ_JOINT, j)
        name = f"lock_joint_{jname}"
        eq = spec.add_equality(name=name)
        eq.type = mujoco.mjtEq.mjEQ_JOINT
        eq.objtype = mujoco.mjtObj.mjOBJ_JOINT
        eq.name1 = jname
        data = np.zeros(mujoco.mjNEQDATA)
        data[0] = d0.qpos[m0.jnt_qposadr[j]]
        eq.data = data
        eq.solref, eq.solimp = solref, LOCK_SOLIMP
        names.append(("rotation", name))
    return names


def _implied(spec, m0, d0, body, bid, solref) -> list[tuple[str, str]]:
    """Already held by the parent's locks: nothing to add."""
    return []


# how a lock is built (see _plan_locks) -> the function that adds its equalities to the
# spec: (spec, m0, d0, body, body id, solref) -> [(lock kind, equality name)]
_LOCK_BUILDERS = {"weld_world": _weld_to_world, "connect": _connect_to_world,
                  "phantom": _weld_to_phantom, "freeze": _freeze_joints, "implied": _implied}


def _compile_with_initial_state(spec: mujoco.MjSpec, qpos: np.ndarray, nv: int,
                                phantom_pos) -> tuple[mujoco.MjModel, np.ndarray]:
    """Add the keyframe ``init`` (``qpos``, then each phantom's slides at its body's
    initial position) and compile; returns the model and the keyframe's qpos."""
    # phantom slide joints come after every character joint (world children added last)
    qpos0 = np.concatenate([qpos] + [pos for _, pos in phantom_pos])
    spec.add_key(name="init", qpos=qpos0.tolist(), qvel=[0.0] * (nv + 3 * len(phantom_pos)))
    m = spec.compile()
    if m.nq != qpos0.size:
        raise AssertionError("unexpected qpos layout after adding the lock phantoms")
    for body, pos in phantom_pos:
        for axis, p in zip("xyz", pos):
            j = _id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{PHANTOM_PREFIX}{body}_{axis}")
            assert qpos0[m.jnt_qposadr[j]] == p, "phantom qpos address moved"
    return m, qpos0


def _anchor_connects_at_initial_state(m: mujoco.MjModel, d0: mujoco.MjData, character: Character,
                                      body_ids, plan) -> None:
    """The compiler computes a connect's second anchor from the reference configuration
    (model.qpos0), not from the initial state: set it to the initial world point."""
    for body, how in plan:
        if how == "connect":
            e = _id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"lock_translation_{body}")
            m.eq_data[e, 3:6] = d0.xpos[body_ids[character.bodies.index(body)]]


def _check_locks_hold(m: mujoco.MjModel, qpos0: np.ndarray) -> None:
    """Every lock is satisfied in the initial state."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    if eq_rows.any() and np.abs(d.efc_pos[eq_rows]).max() > 1e-9:
        raise AssertionError(f"lock constraints are violated in the initial state: {d.efc_pos[eq_rows]}")


def _origin_follows_parent(m: mujoco.MjModel, bid: int) -> bool:
    """Whether body bid's joints (if any) are hinges or balls through its origin, so
    that its origin is fixed in its parent's frame."""
    for j in range(m.body_jntadr[bid], m.body_jntadr[bid] + m.body_jntnum[bid]):
        if int(m.jnt_type[j]) not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL):
            return False
        if np.any(np.abs(m.jnt_pos[j]) > 1e-12):
            return False
    return True


def _hinges_only(m: mujoco.MjModel, bid: int) -> bool:
    """Whether body bid's joints are all hinges (which joint equalities can freeze)."""
    return all(int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE
               for j in range(m.body_jntadr[bid], m.body_jntadr[bid] + m.body_jntnum[bid]))


def _plan_locks(m: mujoco.MjModel, character: Character, body_ids, lock_map) -> list[tuple[str, str]]:
    """How each locked body's locks are built, as (body, how) in parent-first order.

    The cheapest equivalent constraints: a body whose parent's rotation is held
    (locked, or implied) has its rotation locked by freezing its joints ("freeze",
    one row per DoF); a body whose parent is held in rotation and translation
    has its origin held already ("implied", no rows) when its joints turn about
    its origin. Otherwise rotation + translation is one weld to the world
    ("weld_world"), translation a connect ("connect"), rotation a weld to a
    phantom ("phantom"). Every lock keeps the body where the initial state has it.
    """
    held: dict[int, tuple[bool, bool]] = {0: (True, True)}  # body id -> (rotation, translation)
    plan: list[tuple[str, str]] = []
    name_of = {int(bid): name for name, bid in zip(character.bodies, body_ids)}
    for bid in range(1, m.nbody):
        parent = int(m.body_parentid[bid])
        prot, ppos = held.get(parent, (False, False))
        hinges = _hinges_only(m, bid)
        rot = prot and m.body_jntnum[bid] == 0  # a welded child turns with its parent
        pos = prot and ppos and _origin_follows_parent(m, bid)
        kinds = lock_map.get(name_of.get(bid, ""), ())
        if kinds:
            body = name_of[bid]
            want_rot, want_pos = "rotation" in kinds, "translation" in kinds
            if want_rot and not rot and prot and hinges:
                plan.append((body, "freeze"))
                rot = True
            if want_rot and not rot and want_pos and not pos:
                plan.append((body, "weld_world"))
                rot = pos = True
            elif want_rot and not rot:
                plan.append((body, "phantom"))
                rot = True
            elif want_pos and not pos:
                plan.append((body, "connect"))
                pos = True
            if not any(b == body for b, _ in plan):
                plan.append((body, "implied"))
        held[bid] = (rot, pos)
    return plan


def _add_lock(spec: mujoco.MjSpec, name: str, kind, body1: str, body2: str, *, relpos=None,
              relquat=None, solref) -> None:
    """An equality between two bodies. connect: data = anchor on body1 (0: its origin),
    then that point in body2's frame (relpos). weld: data = anchor on body2 (0), relpose
    of body2 in body1's frame (relpos, relquat), torquescale 1."""
    eq = spec.add_equality(name=name)
    eq.type = kind
    eq.objtype = mujoco.mjtObj.mjOBJ_BODY
    eq.name1, eq.name2 = body1, body2
    data = np.zeros(mujoco.mjNEQDATA)
    if relpos is not None:
        data[3:6] = relpos
    if kind == mujoco.mjtEq.mjEQ_WELD:
        data[6:10] = relquat
        data[10] = 1.0
    eq.data = data
    eq.solref = solref
    eq.solimp = LOCK_SOLIMP


def _id(m: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        kind = str(obj).split("mjOBJ_")[-1].split(":")[0].lower()
        raise ValueError(f"the model has no {kind} named {name!r}")
    return i


def _root_joint(m: mujoco.MjModel, root_body: int, character: Character) -> int:
    j = m.body_jntadr[root_body]
    if m.body_jntnum[root_body] != 1 or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"root body {character.root!r} must have exactly one free joint")
    return j


def _layout(m, character, body_ids, qpos0, lock_map, features, sim_dt, scene,
            phantom_ids, equality_ids) -> Layout:
    dof_qpos, dof_qvel, dof_range, act_ids, dof_joint = [], [], [], [], []
    for ji, joint in enumerate(character.joints):
        for dof in joint.dofs:
            j = _id(m, mujoco.mjtObj.mjOBJ_JOINT, dof.name)
            if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"joint {dof.name!r} must be a hinge")
            dof_qpos.append(m.jnt_qposadr[j])
            dof_qvel.append(m.jnt_dofadr[j])
            dof_range.append(m.jnt_range[j])
            a = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, dof.name)
            if m.actuator_trnid[a, 0] != j:
                raise ValueError(f"actuator {dof.name!r} must drive joint {dof.name!r}")
            act_ids.append(a)
            dof_joint.append(ji)
    contact_adr = []
    for name, bid in zip(character.bodies, body_ids):
        found = [s for s in range(m.nsensor)
                 if m.sensor_type[s] == mujoco.mjtSensor.mjSENS_CONTACT
                 and m.sensor_objtype[s] == mujoco.mjtObj.mjOBJ_BODY and m.sensor_objid[s] == bid
                 and m.sensor_reftype[s] == mujoco.mjtObj.mjOBJ_BODY and m.sensor_refid[s] == 0]
        if not found:
            raise ValueError(f"the model has no contact sensor between body {name!r} and the world")
        contact_adr.append(m.sensor_adr[found[0]])
    com = [s for s in range(m.nsensor)
           if m.sensor_type[s] == mujoco.mjtSensor.mjSENS_SUBTREELINVEL and m.sensor_objid[s] == body_ids[0]]
    if not com:
        raise ValueError(f"the model has no subtreelinvel sensor on root body {character.root!r}")
    root_jnt = _root_joint(m, body_ids[0], character)
    body_mass = m.body_mass[body_ids].copy()
    return Layout(
        nq=m.nq, nv=m.nv, nu=m.nu, nbody=m.nbody, nsensordata=m.nsensordata,
        body_ids=body_ids.astype(np.int32),
        body_mass=body_mass,
        total_mass=float(body_mass.sum()),
        dof_qpos_adr=np.array(dof_qpos, np.int32),
        dof_qvel_adr=np.array(dof_qvel, np.int32),
        dof_range=np.array(dof_range, float),
        actuator_ids=np.array(act_ids, np.int32),
        dof_joint=np.array(dof_joint, np.int32),
        torque_limit=np.array([j.torque_limit for j in character.joints], float),
        root_qpos_adr=int(m.jnt_qposadr[root_jnt]),
        root_qvel_adr=int(m.jnt_dofadr[root_jnt]),
        contact_adr=np.array(contact_adr, np.int32),
        com_vel_adr=int(m.sensor_adr[com[0]]),
        ground_ok=np.array([b in character.ground_ok for b in character.bodies]),
        qpos0=qpos0.copy(),
        qvel0=np.zeros(m.nv),
        locked=dict(lock_map),
        sim_dt=float(sim_dt),
        scene=scene,
        scene_features=features,
        phantom_ids=phantom_ids,
        equality_ids=equality_ids,
    )
