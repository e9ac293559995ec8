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


# -- the Walker is unchanged ------------------------------------------------------

# sha256 of these arrays of the Walker's compiled model (flat scene, stand pose) as the
# Python descriptor built it before descriptors became files; MuJoCo is pinned
WALKER_FIELDS = ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange",
                 "actuator_ctrlrange", "actuator_trnid", "sensor_type", "sensor_objid",
                 "sensor_adr", "jnt_range", "jnt_axis", "body_mass", "body_pos", "geom_size",
                 "geom_contype", "geom_conaffinity", "dof_armature", "dof_damping", "qpos0")
WALKER_DIGEST = "14311b77b3bfbf270f408554be6c3bc6a6bad59d902f89ef5c5ed117cf37304d"


def test_the_walker_compiles_to_the_model_its_python_descriptor_built():
    import hashlib

    model, _ = build(characters.get("walker"))
    digest = hashlib.sha256()
    for name in WALKER_FIELDS:
        digest.update(np.ascontiguousarray(getattr(model, name)).tobytes())
    assert digest.hexdigest() == WALKER_DIGEST
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


# -- init --------------------------------------------------------------------------

def test_init_reproduces_the_walkers_mirror_signs_pairs_and_roles():
    walker = characters.get("walker")
    drafted = yaml.safe_load(draft_lib.draft(walker.mjcf).text)
    signs = {n: s for j in drafted["joints"] for n, s in j["dofs"].items()}
    assert signs == {d.name: d.mirror for d in walker.dofs}
    assert sorted(map(tuple, drafted["pairs"].values())) == sorted(walker.limb_pairs.values())
    assert drafted["roles"] == walker.roles
    assert set(drafted["ground_contacts"]) == walker.ground_ok


@pytest.fixture
def dm_copy(tmp_path):
    """dm_control's MJCFs in a folder of their own, for drafts to be written beside."""
    out = tmp_path / "dm"
    shutil.copytree(DM, out, ignore=shutil.ignore_patterns("*.yaml"))
    return out


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_init_drafts_of_the_bundled_mjcfs_load_and_mirror_exactly(dm_copy, name):
    draft = draft_lib.draft(dm_copy / f"{name}.xml")
    (dm_copy / f"{name}.yaml").write_text(draft.text)
    char = descriptor.load(dm_copy / f"{name}.yaml")
    assert len(char.limb_pairs) >= 5 and char.n_dof >= 16
    assert _mirror_error(char, np.random.default_rng(1)) < 1e-6
    bundled = characters.get(name)
    assert {d.name: d.mirror for d in char.dofs} == {d.name: d.mirror for d in bundled.dofs}
    assert any("replaced by Anima's PD actuators" in n for n in draft.notes)


def _cli(capsys, *argv):
    from anima import cli

    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_character_list_prints_each_bundled_character_name_first(capsys):
    code, out, _ = _cli(capsys, "character", "list")
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == list(characters.BUNDLED)


def test_character_show_prints_dofs_with_mirror_signs_pairs_and_roles(capsys):
    code, out, _ = _cli(capsys, "character", "show", "quadruped")
    assert code == 0
    assert "yaw_front_left  axis (0, 0, 1)  range [-50, 50] deg  mirror -1" in out
    assert "hip_front (hip_front_left / hip_front_right)" in out
    assert "roles: pelvis=torso, chest=torso" in out


def test_character_init_writes_a_descriptor_a_spec_can_use_and_keeps_an_existing_one(
        capsys, dm_copy):
    code, out, _ = _cli(capsys, "character", "init", str(dm_copy / "humanoid.xml"))
    assert code == 0 and (dm_copy / "humanoid.yaml").is_file()
    assert "note: hinge 'right_hip_y': range [-110, 20]" in out
    spec_file = dm_copy / "run.yaml"
    spec_file.write_text("character: humanoid.yaml\nrealtime_info:\n"
                         "  - {label: CoMVelX, min: 0.0, max: 1.0}\n")
    from anima import spec as spec_lib

    assert spec_lib.load(spec_file).character_desc.n_dof == 21
    code, _, err = _cli(capsys, "character", "init", str(dm_copy / "humanoid.xml"))
    assert code == 2 and err.count("\n") == 1 and "exists: pass --force" in err


BALL = """<mujoco><worldbody><body name="root"><freejoint/><geom size="0.1"/>
  <body name="arm"><joint name="shoulder" type="ball"/><geom size="0.05" pos="0 0 -0.2"/></body>
</body></worldbody></mujoco>"""
SLIDE = BALL.replace('type="ball"', 'type="slide" axis="0 0 1"')
NO_ROOT = BALL.replace("<freejoint/>", "")
BROKEN = BALL.replace("</mujoco>", "")


@pytest.mark.parametrize("xml, rule", [
    (BALL, "ball joint 'shoulder' (body 'arm'): Anima actuates hinges; replace it with three hinges"),
    (SLIDE, "slide joint 'shoulder' (body 'arm'): Anima actuates hinges only"),
    (NO_ROOT, "no body hangs from the world by a free joint"),
    (BROKEN, "mjcf: model.xml does not compile: "),
])
def test_init_refuses_what_anima_cannot_simulate_in_one_line(capsys, tmp_path, xml, rule):
    (tmp_path / "model.xml").write_text(xml)
    code, _, err = _cli(capsys, "character", "init", str(tmp_path / "model.xml"))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert rule in err, err


# -- descriptor rules ----------------------------------------------------------------

ARMS = Path(__file__).parent / "data" / "arms"  # two arms on a ball, the smallest character
ARM = (ARMS / "arms.xml").read_text()
ARM_YAML = yaml.safe_load((ARMS / "arms.yaml").read_text())


def _descriptor(tmp_path, **changes):
    (tmp_path / "arms.xml").write_text(ARM)
    data = {**ARM_YAML, **changes}
    path = tmp_path / "arms.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_valid_descriptor_loads_and_its_ranges_replace_the_mjcfs(tmp_path):
    char = descriptor.load(_descriptor(tmp_path))
    assert char.joint("right_arm").dofs[0].range_deg == (-60.0, 30.0)
    model, layout = build(char)
    assert np.allclose(np.degrees(model.jnt_range[model.joint("right_lift").id]), [-60, 30])
    assert _mirror_error(char, np.random.default_rng(0)) < 1e-6


@pytest.mark.parametrize("changes, rule", [
    ({"colour": "red"}, "colour: unknown key"),
    ({"root": "left_arm"}, "root: body 'left_arm' must be a child of the world with one free joint"),
    ({"joints": [{**ARM_YAML["joints"][0], "dofs": {"elbow": 1}}]}, "joints[0].dofs.elbow: the MJCF has no joint named 'elbow'"),
    ({"joints": [ARM_YAML["joints"][0], {**ARM_YAML["joints"][1], "ranges": {}}]},
     "pairs.arms: 'right_lift' range [-30.0, 60.0] is not the mirror (sign -1) of 'left_lift' "
     "range [-30.0, 60.0]"),
    ({"roles": {"tail": "root"}}, "roles.tail: unknown role"),
    ({"ground_contacts": ["foot"]}, "ground_contacts: 'foot' is not one of the character's bodies"),
    ({"mjcf": "nowhere.xml"}, "mjcf: no such file"),
    ({"joints": [{**ARM_YAML["joints"][0], "kp": -1}]}, "joints[0].kp: must be a positive number"),
])
def test_a_broken_descriptor_is_one_line_naming_the_file_and_the_field(tmp_path, changes, rule):
    path = _descriptor(tmp_path, **changes)
    with pytest.raises(descriptor.DescriptorError) as err:
        descriptor.load(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)
    assert rule in str(err.value), str(err.value)


# -- the spec and the character -----------------------------------------------------

def _check(capsys, tmp_path, text):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return _cli(capsys, "check", str(path))


@pytest.mark.parametrize("text, rule", [
    ("character: quadruped\nrealtime_positions:\n  - {label: LeftHand, min: [0, 0, 0], max: [1, 1, 1]}\n",
     "realtime_positions[0].label: LeftHand reads the role left_hand, which character 'quadruped' has not got"),
    ("character: quadruped\nrewards:\n  - {label: TorsoUpright, objective: maximize, tol_min: 0, tol_max: 1, priority: 1}\n"
     "termination: {head_below: 0.3}\n",
     "termination.head_below: HeadHeightRelFeet reads the roles head, left_foot, right_foot"),
    ("character: humanoid\nrewards:\n  - {label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 1, priority: 1}\n"
     "locks: {left_hand_grip: rotation}\n", "locks"),
    ("character: humanoid\nrewards:\n  - {label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 1, priority: 1}\n"
     "symmetry: {thighs: S}\n", "symmetry"),
    ("character: robots/dog.yaml\n", "character: "),
])
def test_a_spec_that_does_not_fit_its_character_is_one_line(capsys, tmp_path, text, rule):
    code, _, err = _check(capsys, tmp_path, text)
    assert code == 2 and err.count("\n") == 1, err
    assert rule in err, err


def test_a_quadruped_spec_without_head_below_ends_episodes_by_contacts_only(tmp_path):
    from anima import spec as spec_lib

    spec = spec_lib.loads("character: quadruped\nrewards:\n  - {label: TorsoUpright, "
                          "objective: maximize, tol_min: 0, tol_max: 1, priority: 1}\n")
    assert spec.termination.head_below is None
    assert set(spec.termination.allowed_contacts) == characters.get("quadruped").ground_ok


def test_check_warns_about_targets_written_for_another_body_size(capsys, tmp_path):
    code, out, err = _check(capsys, tmp_path, (
        "character: humanoid\nrealtime_info:\n  - {label: PelvisHeight, min: 0.4, max: 1.0}\n"
        "rewards:\n  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 2.0, "
        "tol_max: 3.0, priority: 0.1}\n"))
    assert code == 0
    assert ("realtime_info[0] (PelvisHeight): max 1.0 m is above the humanoid's standing "
            "PelvisHeight (0.86 m)") in err
    assert "rewards[0] (HeadHeightRelFeet): tol_min 2.0 m is more than the humanoid's height" in err
    code, out, err = _check(capsys, tmp_path, (
        "character: walker\nrealtime_info:\n  - {label: PelvisHeight, min: 0.4, max: 1.0}\n"))
    assert "standing" not in err  # the Walker's pelvis stands at 1.0 m


def test_a_run_of_a_descriptor_file_plays_from_its_run_directory(tmp_path):
    from anima import policy, spec as spec_lib, train

    shutil.copytree(DM, tmp_path / "chars")
    (tmp_path / "specs").mkdir()
    spec_file = tmp_path / "specs" / "run.yaml"
    spec_file.write_text("character: ../chars/quadruped.yaml\nrealtime_info:\n"
                         "  - {label: CoMVelX, min: 0.0, max: 1.0}\n"
                         "training: {preset: fast, envs: 4, unroll: 8, batch_size: 16, hidden: [8]}\n")
    run = tmp_path / "runs" / "one"
    spec = spec_lib.load(spec_file)
    train.train(spec, run, steps=32, progress=lambda line: None)
    assert yaml.safe_load((run / "spec.yaml").read_text())["character"] == "../../chars/quadruped.yaml"
    assert policy.load(run).spec.character_desc.name == "quadruped"
    train.train(spec, run, steps=64, resume=True, progress=lambda line: None)  # resumes


# -- gait metrics on four feet -------------------------------------------------------

def test_a_trot_reads_positive_on_the_diagonals_and_negative_laterally():
    from anima import metrics

    t = np.arange(400)
    phase = (t // 10) % 2  # 10 steps down, 10 up
    trace = {"contact:fl": phase, "contact:fr": 1 - phase, "contact:hl": 1 - phase,
             "contact:hr": phase}
    row = metrics._many_feet_metrics(trace, 0.025)
    corr = row["pair_correlations"]
    assert corr["fl|hr"] == pytest.approx(1.0) and corr["fr|hl"] == pytest.approx(1.0)
    assert corr["fl|fr"] == pytest.approx(-1.0) and corr["hl|hr"] == pytest.approx(-1.0)
    assert row["flight_steps"] == 0 and row["feet_footfalls"]["fl"].startswith(".........." + "#" * 10)
    summary = metrics.summarize([{**row, "sums": {}}])
    assert summary["gait"]["pair_correlations"]["fl|hr"] == pytest.approx(1.0)
