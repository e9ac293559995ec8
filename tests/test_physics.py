"""The Walker model, its layout, locks and the CPU backend (mujoco.batch)."""

import mujoco
import numpy as np
import pytest

from anima import characters
WALKER = characters.get("walker")
from anima.physics import Backend, RawState
from anima.physics.cpu import CpuBackend
from anima.physics.model import build

SUB = 4  # substeps per control step: 50 Hz control at sim_dt 0.005
CTRL_DT = 0.005 * SUB
ARMS = {"left_upper_arm", "left_forearm", "left_hand", "right_upper_arm", "right_forearm", "right_hand"}


def quat_angle_deg(q, q0):
    """Angle of the rotation between unit quaternions (..., 4)."""
    d = np.abs(np.sum(q * q0, axis=-1)).clip(0.0, 1.0)
    return np.degrees(2.0 * np.arccos(d))


def run(backend, layout, seconds, actions="zero", seed=0, strength=None):
    """Step ``seconds`` of control; yield the raw state after every step."""
    rng = np.random.default_rng(seed)
    n = backend.nsim
    lo, hi = layout.dof_range[:, 0], layout.dof_range[:, 1]
    full = np.ones((n, len(layout.torque_limit))) if strength is None else strength
    for _ in range(int(round(seconds / CTRL_DT))):
        if actions == "zero":
            targets, s = np.zeros((n, lo.size)), full
        else:
            targets, s = rng.uniform(lo, hi, (n, lo.size)), rng.uniform(0, 1, full.shape)
        diverged = backend.step(targets, s)
        assert not diverged.any()
        yield backend.raw()


@pytest.fixture(scope="module")
def flat():
    return build(WALKER)


# -- the model -----------------------------------------------------------------

def test_bodies_joints_and_actuators_follow_the_descriptor(flat):
    m, lay = flat
    assert m.nbody == 17  # world + 16
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody)]
    assert sorted(names) == sorted(WALKER.bodies)
    root = m.body("pelvis")
    assert m.jnt_type[root.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, root.jntadr[0]) == "root"
    for hand in ("left_hand", "right_hand"):
        assert m.body(hand).jntnum[0] == 0  # fixed to the forearm
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 26 and m.njnt == 27 and m.nu == 26
    actuated_bodies = {int(m.jnt_bodyid[m.actuator_trnid[a, 0]]) for a in range(m.nu)}
    assert len(actuated_bodies) == 13

    for ji, joint in enumerate(WALKER.joints):
        body = m.body(joint.name).id
        # the joint's DoFs are its body's joints, in descriptor order
        ids = [m.joint(d.name).id for d in joint.dofs]
        assert ids == list(range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body]))
        for dof in joint.dofs:
            j = m.joint(dof.name)
            assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
            np.testing.assert_allclose(j.axis, dof.axis)
            np.testing.assert_allclose(j.range, np.radians(dof.range_deg))
            a = m.actuator(dof.name)
            assert a.trnid[0] == j.id
            assert a.gainprm[0] == joint.kp and a.biasprm[1] == -joint.kp and a.biasprm[2] == -joint.kv
            assert a.forcelimited[0] and tuple(a.forcerange) == (-joint.torque_limit, joint.torque_limit)
            np.testing.assert_allclose(a.ctrlrange, np.radians(dof.range_deg))
            k = WALKER.dof_names.index(dof.name)
            assert lay.dof_joint[k] == ji and lay.actuator_ids[k] == a.id
            assert lay.dof_qpos_adr[k] == j.qposadr[0] and lay.dof_qvel_adr[k] == j.dofadr[0]
    np.testing.assert_allclose(lay.torque_limit, [j.torque_limit for j in WALKER.joints])
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == 0.005


def test_proportions_human(flat):
    m, lay = flat
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_forward(m, d)
    top = max(d.geom_xpos[g, 2] + m.geom_rbound[g] for g in range(m.ngeom)
              if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)
    assert 1.65 < top < 1.75  # standing on z = 0
    assert 68 < lay.total_mass < 72
    np.testing.assert_allclose(lay.body_mass, m.body_mass[lay.body_ids])
    assert lay.body_mass[WALKER.bodies.index("chest")] > lay.body_mass[WALKER.bodies.index("head")]
    assert 0.9 < d.subtree_com[lay.body_ids[0], 2] < 1.1  # centre of mass near the hips


def test_layout_indexes_the_right_fields(flat):
    m, lay = flat
    assert (lay.nq, lay.nv, lay.nu, lay.nbody, lay.nsensordata) == (m.nq, m.nv, m.nu, m.nbody, m.nsensordata)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in lay.body_ids] == list(WALKER.bodies)
    for body, adr in zip(WALKER.bodies, lay.contact_adr):
        s = m.sensor(f"contact_{body}")
        assert s.adr[0] == adr and s.objid[0] == m.body(body).id
    assert m.sensor("com_vel").adr[0] == lay.com_vel_adr
    assert lay.root_qpos_adr == 0 and lay.root_qvel_adr == 0
    assert list(lay.ground_ok) == [b in ("left_foot", "right_foot") for b in WALKER.bodies]
    assert lay.qvel0.shape == (m.nv,) and not lay.qvel0.any()
    assert lay.locked == {}
    np.testing.assert_array_equal(m.key("init").qpos, lay.qpos0)


def test_placement_on_the_ground_feet_flat(flat):
    m, lay = flat
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_forward(m, d)
    for foot in ("left_foot", "right_foot"):
        np.testing.assert_allclose(d.xquat[m.body(foot).id], [1, 0, 0, 0], atol=1e-12)
        g = m.geom(foot).id
        bottom = d.geom_xpos[g, 2] - m.geom_size[g, 2]
        assert abs(bottom) < 1e-9  # the lowest point touches z = 0
    assert abs(lay.qpos0[2] - 1.0) < 1e-9  # pelvis 1 m above the ground
    # distance of every character geom to the floor: 0 for the feet, clear for the rest
    floor = m.geom("floor").id
    dist = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g):
            mujoco.mj_geomDistance(m, d, g, floor, 1.0, None) for g in range(m.ngeom) if g != floor}
    assert abs(dist.pop("left_foot")) < 1e-9 and abs(dist.pop("right_foot")) < 1e-9
    assert min(dist.values()) > 0.05
    assert lay.qpos0[0] == lay.qpos0[1] == 0.0


def test_pose_applied_clipped_and_lifted_onto_the_ground():
    pose = {"left_shin_flex": 60.0, "left_thigh_flex": -30.0, "head_flex": 99.0}
    m, lay = build(WALKER, pose_deg=pose, root_xy=(1.0, -2.0))
    q = dict(zip(WALKER.dof_names, lay.qpos0[lay.dof_qpos_adr]))
    assert q["left_shin_flex"] == pytest.approx(np.radians(60.0))
    assert q["left_thigh_flex"] == pytest.approx(np.radians(-30.0))
    assert q["head_flex"] == pytest.approx(np.radians(10.0))  # clipped to [-30, 10]
    assert q["right_shin_flex"] == 0.0
    np.testing.assert_allclose(lay.qpos0[:2], [1.0, -2.0])
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_forward(m, d)
    # the straight right leg is lowest: its foot on the ground, the bent left one lifted
    rf, lf = m.geom("right_foot").id, m.geom("left_foot").id
    assert abs(d.geom_xpos[rf, 2] - m.geom_size[rf, 2]) < 1e-9
    assert d.geom_xpos[lf, 2] - m.geom_size[lf, 2] > 0.05


@pytest.mark.parametrize("kwargs, words", [
    (dict(scene="moon"), "scene"),
    (dict(scene_options={"step_height": 0.1}), "option"),
    (dict(pose_deg={"tail_wag": 3.0}), "tail_wag"),
    (dict(locks={"tail": ["rotation"]}), "tail"),
    (dict(locks={"head": ["scale"]}), "scale"),
    (dict(sim_dt=0.0), "sim_dt"),
])
def test_bad_arguments_raise_value_error(kwargs, words):
    with pytest.raises(ValueError, match=words):
        build(WALKER, **kwargs)


# -- the backend ---------------------------------------------------------------

def test_raw_state_shapes_and_views(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=3, substeps=SUB)
    assert isinstance(be, Backend)
    assert be.nsim == 3 and be.substeps == SUB
    r = be.raw()
    assert isinstance(r, RawState)
    shapes = dict(qpos=(3, m.nq), qvel=(3, m.nv), xpos=(3, m.nbody, 3), xquat=(3, m.nbody, 4),
                  xipos=(3, m.nbody, 3), cvel=(3, m.nbody, 6), subtree_com=(3, m.nbody, 3),
                  sensordata=(3, m.nsensordata), actuator_force=(3, m.nu), time=(3,))
    for name, shape in shapes.items():
        a = getattr(r, name)
        assert a.shape == shape and a.dtype == np.float64, name
        assert not a.flags.writeable, name
    # derived fields are current at the initial state, before any step
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(r.xpos[1], d.xpos, atol=1e-12)
    np.testing.assert_allclose(r.sensordata[1], d.sensordata, atol=1e-12)
    copy = be.raw(copy=True)
    be.step(np.zeros((3, 26)), np.ones((3, 13)))
    assert r.time[0] == pytest.approx(CTRL_DT) and copy.time[0] == 0.0  # views are live, copies not


def test_stands_still_for_5_seconds(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=2, substeps=SUB)
    z0 = lay.qpos0[2]
    worst_z = worst_angle = worst_tilt = 0.0
    for r in run(be, lay, 5.0):
        worst_z = max(worst_z, np.abs(r.qpos[:, 2] - z0).max())
        worst_angle = max(worst_angle, np.abs(r.qpos[:, lay.dof_qpos_adr]).max())
        worst_tilt = max(worst_tilt, quat_angle_deg(r.qpos[:, 3:7], lay.qpos0[3:7]).max())
        touching = r.sensordata[:, lay.contact_adr] > 0
        assert not touching[:, ~lay.ground_ok].any()  # nothing but the feet on the ground
        assert touching[:, lay.ground_ok].all()  # both feet down all along
    assert worst_z < 0.01
    assert np.degrees(worst_angle) < 1.0
    assert worst_tilt < 1.0
    assert np.abs(be.raw().sensordata[:, lay.com_vel_adr:lay.com_vel_adr + 3]).max() < 0.01


def test_every_body_locked_does_not_move():
    m, lay = build(WALKER, locks={b: ["rotation", "translation"] for b in WALKER.bodies})
    be = CpuBackend(m, lay, nsim=3, substeps=SUB)
    x0, q0 = be.raw().xpos.copy(), be.raw().xquat.copy()
    for r in run(be, lay, 2.0, actions="random"):
        ids = lay.body_ids
        assert np.linalg.norm(r.xpos[:, ids] - x0[:, ids], axis=-1).max() < 1e-3
        assert quat_angle_deg(r.xquat[:, ids], q0[:, ids]).max() < 0.1


@pytest.mark.parametrize("body", ["pelvis", "chest"])
def test_rotation_lock_holds_orientation_lets_translate(body):
    m, lay = build(WALKER, locks={body: ["rotation"]})
    be = CpuBackend(m, lay, nsim=3, substeps=SUB)
    b = lay.body_ids[WALKER.bodies.index(body)]
    x0, q0 = be.raw().xpos[:, b].copy(), be.raw().xquat[:, b].copy()
    worst, moved = 0.0, 0.0
    for r in run(be, lay, 10.0, actions="random", seed=1):
        worst = max(worst, quat_angle_deg(r.xquat[:, b], q0).max())
        moved = max(moved, np.linalg.norm(r.xpos[:, b] - x0, axis=-1).min())
    assert worst < 2.0
    assert moved > 0.05


def test_translation_lock_holds_position_lets_turn():
    m, lay = build(WALKER, locks={"chest": ["translation"]})
    be = CpuBackend(m, lay, nsim=3, substeps=SUB)
    b = lay.body_ids[WALKER.bodies.index("chest")]
    x0, q0 = be.raw().xpos[:, b].copy(), be.raw().xquat[:, b].copy()
    worst, turned = 0.0, 0.0
    for r in run(be, lay, 10.0, actions="random", seed=2):
        worst = max(worst, np.linalg.norm(r.xpos[:, b] - x0, axis=-1).max())
        turned = max(turned, quat_angle_deg(r.xquat[:, b], q0).min())
    assert worst < 0.01
    assert turned > 10.0


def test_locks_build_only_what_is_asked():
    m, lay = build(WALKER, locks={"chest": ["rotation"], "head": ["rotation"],
                                  "left_foot": ["translation"], "pelvis": []})
    assert lay.locked == {"chest": ("rotation",), "head": ("rotation",), "left_foot": ("translation",)}
    assert m.nbody == 18 and m.nv == 35  # one phantom (chest) with 3 slides
    assert lay.phantom_ids == {"chest": m.body("phantom_chest").id}
    assert m.body("phantom_chest").geomnum[0] == 0 and m.body_gravcomp[lay.phantom_ids["chest"]] == 1
    # the head's rotation, with its parent's held, is its neck joint frozen
    heads = [m.eq_type[e] for e in lay.equality_ids[("head", "rotation")]]
    assert heads == [mujoco.mjtEq.mjEQ_JOINT] * 2
    assert [m.eq_type[e] for e in lay.equality_ids[("left_foot", "translation")]] == [mujoco.mjtEq.mjEQ_CONNECT]
    # the phantom starts where the chest is
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.xpos[lay.phantom_ids["chest"]], d.xpos[m.body("chest").id])
    unlocked, _ = build(WALKER)
    assert unlocked.neq == 0


def test_strength_zero_collapses_the_character(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=2, substeps=SUB)
    strength = np.ones((2, 13))
    strength[1] = 0.0  # limp everywhere, in the second simulation only
    for _ in run(be, lay, 2.0, strength=strength):
        pass
    r = be.raw()
    assert abs(r.qpos[0, 2] - lay.qpos0[2]) < 0.01  # stands
    assert r.qpos[1, 2] < lay.qpos0[2] - 0.3  # folded over
    head = WALKER.bodies.index("head")
    assert r.sensordata[1, lay.contact_adr[head]] > 0  # head on the ground
    assert not (r.sensordata[0, lay.contact_adr][~lay.ground_ok] > 0).any()
    assert np.abs(r.actuator_force[1]).max() == 0.0


def test_strength_per_joint_and_per_simulation():
    # the pelvis held in place, upper arms raised 90 degrees forward
    pose = WALKER.poses["arms_forward"]
    m, lay = build(WALKER, pose_deg=pose, locks={"pelvis": ["rotation", "translation"]})
    be = CpuBackend(m, lay, nsim=3, substeps=SUB)
    targets = np.radians([pose.get(n, 0.0) for n in WALKER.dof_names])[None].repeat(3, 0)
    arms = [i for i, j in enumerate(WALKER.joints) if j.name.endswith("_upper_arm")]
    strength = np.ones((3, 13))
    strength[1, arms] = 0.0  # limp shoulders
    strength[2, arms] = 0.5  # half: 50 N·m, several times the arm's weight torque
    for _ in range(100):  # 2 s
        assert not be.step(targets, strength).any()
    r = be.raw()
    flex = [lay.dof_qpos_adr[WALKER.dof_names.index(n)] for n in ("left_upper_arm_flex", "right_upper_arm_flex")]
    arm = np.degrees(r.qpos[:, flex])
    # held (PD sag under the arm's weight, 11 N·m / 200 N·m/rad: about 3 degrees)
    assert np.abs(arm[[0, 2]] - 90.0).max() < 6.0
    assert arm[1].max() < 30.0  # the limp arms fell
    elbow = [lay.dof_qpos_adr[WALKER.dof_names.index("left_forearm_flex")]]
    assert np.abs(np.degrees(r.qpos[:, elbow])).max() < 5.0  # elbows at full strength everywhere
    # each simulation's torque limits are strength * torque_limit
    fr = be.batch.expanded("actuator_forcerange")
    k = lay.actuator_ids[WALKER.dof_names.index("left_upper_arm_flex")]
    np.testing.assert_allclose(fr[:, k], [[-100, 100], [0, 0], [-50, 50]])


def test_diverged_simulation_is_flagged_and_isolated(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=4, substeps=SUB)
    ref = CpuBackend(m, lay, nsim=4, substeps=SUB)
    qvel = np.zeros((1, m.nv))
    qvel[0, 6:] = 1e6  # every joint spinning absurdly fast
    be.reset([2], lay.qpos0[None], qvel)
    rng = np.random.default_rng(3)
    targets = rng.uniform(lay.dof_range[:, 0], lay.dof_range[:, 1], (4, 26))
    strength = np.ones((4, 13))
    bad = be.step(targets, strength)
    ref.step(targets, strength)
    assert bad.tolist() == [False, False, True, False]
    ok = [0, 1, 3]
    np.testing.assert_array_equal(be.raw().qpos[ok], ref.raw().qpos[ok])  # bit-identical
    # NaN targets: MuJoCo resets the simulation with a warning; flagged as well
    targets[0, 5] = np.nan
    bad = be.step(targets, strength)
    assert bad[0] and not bad[[1, 3]].any()
    be.reset([0, 2], np.repeat(lay.qpos0[None], 2, 0), np.zeros((2, m.nv)))
    targets[0, 5] = 0.0
    assert not be.step(targets, strength).any()


def test_reset_restores_the_initial_state(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=4, substeps=SUB)
    x_init = be.raw().xpos.copy()
    for _ in run(be, lay, 1.0, actions="random"):
        pass
    assert np.abs(be.raw().qpos[:, lay.dof_qpos_adr]).max() > 0.1
    ids = np.array([3, 1])  # any order
    be.reset(ids, np.repeat(lay.qpos0[None], 2, 0), np.repeat(lay.qvel0[None], 2, 0))
    r = be.raw()
    np.testing.assert_array_equal(r.qpos[[1, 3]], np.repeat(lay.qpos0[None], 2, 0))
    assert not r.qvel[[1, 3]].any() and not r.time[[1, 3]].any()
    np.testing.assert_allclose(r.xpos[[1, 3]], x_init[[1, 3]], atol=1e-12)  # derived fields too
    assert r.time[0] > 0.9 and np.abs(r.qpos[0] - lay.qpos0).max() > 0.01  # others untouched


def test_derived_fields_describe_the_state_after_the_step(flat):
    m, lay = flat
    be = CpuBackend(m, lay, nsim=2, substeps=SUB)
    for _ in run(be, lay, 0.5, actions="random"):
        pass
    r = be.raw()
    d = mujoco.MjData(m)
    for i in range(2):
        d.qpos[:], d.qvel[:] = r.qpos[i], r.qvel[i]
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(r.xpos[i], d.xpos, atol=1e-12)
        np.testing.assert_allclose(r.xquat[i], d.xquat, atol=1e-12)
        np.testing.assert_allclose(r.cvel[i], d.cvel, atol=1e-9)
        np.testing.assert_allclose(r.subtree_com[i], d.subtree_com, atol=1e-12)
        np.testing.assert_allclose(r.sensordata[i], d.sensordata, atol=1e-9)  # contacts, CoM velocity


def test_locks_hold_where_a_posed_start_puts_the_bodies():
    # away from the model's reference configuration: the locks keep the posed placement
    pose = {"spine_flex": 15.0, "chest_twist": 10.0, "head_flex": -20.0, "left_thigh_flex": -40.0,
            "left_shin_flex": 60.0, "right_thigh_abduct": -20.0, "left_upper_arm_flex": 45.0}
    locks = {"head": ["rotation"], "chest": ["rotation"], "left_foot": ["translation"],
             "right_hand": ["translation"], "left_forearm": ["rotation", "translation"]}
    m, lay = build(WALKER, pose_deg=pose, locks=locks, root_xy=(0.5, 0.5))
    be = CpuBackend(m, lay, nsim=2, substeps=SUB)
    r = be.raw()
    d = mujoco.MjData(m)
    d.qpos[:] = lay.qpos0
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(r.xpos[0], d.xpos, atol=1e-12)
    ids = {b: lay.body_ids[WALKER.bodies.index(b)] for b in locks}
    x0 = {b: d.xpos[i].copy() for b, i in ids.items()}
    q0 = {b: d.xquat[i].copy() for b, i in ids.items()}
    for r in run(be, lay, 2.0, actions="random", seed=4):
        for b, kinds in locks.items():
            if "translation" in kinds:
                assert np.linalg.norm(r.xpos[:, ids[b]] - x0[b], axis=-1).max() < 0.01, b
            if "rotation" in kinds:
                assert quat_angle_deg(r.xquat[:, ids[b]], q0[b]).max() < 2.0, b


@pytest.mark.parametrize("seed", range(5))
def test_random_poses_and_lock_sets_hold_their_initial_placement(seed):
    rng = np.random.default_rng(seed)
    pose = {d.name: rng.uniform(*d.range_deg) for d in WALKER.dofs}
    kinds = [None, ["rotation"], ["translation"], ["rotation", "translation"]]
    locks = {b: k for b in WALKER.bodies if (k := kinds[rng.integers(0, 4)])}
    m, lay = build(WALKER, pose_deg=pose, locks=locks)
    be = CpuBackend(m, lay, nsim=1, substeps=SUB)
    x0, q0 = be.raw().xpos.copy(), be.raw().xquat.copy()
    targets = lay.qpos0[lay.dof_qpos_adr][None]
    for _ in range(25):  # 0.5 s holding the pose
        assert not be.step(targets, np.ones((1, 13))).any()
    r = be.raw()
    for b, k in locks.items():
        i = lay.body_ids[WALKER.bodies.index(b)]
        if "translation" in k:
            assert np.linalg.norm(r.xpos[0, i] - x0[0, i]) < 0.005, (b, k)
        if "rotation" in k:
            assert quat_angle_deg(r.xquat[0, i], q0[0, i]) < 0.5, (b, k)
