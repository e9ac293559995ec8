"""The spec layer: loading, normalization, derived reward terms, warnings, and
one hand-written message per validation rule."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from anima import spec as S
from anima import characters
WALKER = characters.get("walker")

DATA = Path(__file__).parent / "data"

# the smallest thing to learn: one real-time item (its auto term has priority 0.3)
RT = "realtime_info: [{label: CoMVelX, min: 0, max: 3}]\n"


def reward(label="CoMVelX", objective="maximize", tol_min=0.0, tol_max=5.0, priority=0.4):
    return dict(label=label, objective=objective, tol_min=tol_min, tol_max=tol_max,
                priority=priority)


def error(text: str, base_dir: Path = Path(".")) -> str:
    with pytest.raises(S.SpecError) as info:
        S.loads(text, base_dir)
    return str(info.value)


# --------------------------------------------------------------------------
# Loading a valid spec


def test_minimal_spec_gets_every_default():
    spec = S.loads(RT)
    assert spec.character == "walker" and spec.character_desc is WALKER
    assert spec.plugins == ()
    assert spec.scene.type == "flat" and spec.scene.options == {}
    assert (spec.physics.sim_dt, spec.physics.ctrl_dt) == (0.005, 0.025)
    assert spec.physics.backend == "cpu" and spec.physics.reset_noise_deg == 2.0
    assert spec.physics.substeps == 5
    assert spec.poses == {} and spec.poses_file is None
    assert spec.initial_pose_name == "stand" and spec.initial_pose == {}
    item = spec.realtime_info[0]
    assert (item.min, item.max, item.generation) == (0.0, 3.0, "random_at_episode_start")
    assert (item.period_s, item.interval_s) == (10.0, 2.0)
    assert item.error_reward == S.ErrorReward(tol_min=0.2, tol_max=2.0, priority=0.3)
    assert spec.realtime_positions == () and spec.rewards == ()
    assert spec.symmetry == dict.fromkeys(WALKER.limb_pairs, "none")
    assert spec.locks == {}
    t = spec.termination
    assert (t.head_below, t.ground_contact, t.max_seconds) == (0.6, True, 10.0)
    assert t.allowed_contacts == ("left_foot", "right_foot")
    assert spec.training == S.Training(preset="fast")
    assert spec.training.steps is None and spec.training.hidden is None
    assert spec.warnings == ()


def test_full_spec_loads_with_every_section():
    spec = S.load(DATA / "full.yaml")
    assert spec.base_dir == DATA.resolve()
    assert spec.plugins == ("my_labels.py",)
    assert spec.scene.type == "stairs"
    assert spec.scene.options["step_height"] == 0.12 and spec.scene.options["steps"] == 6
    assert spec.scene.options["step_depth"] == 0.4  # the default, filled in
    assert spec.physics == S.Physics(sim_dt=0.004, ctrl_dt=0.02, reset_noise_deg=1.5)
    assert spec.physics.substeps == 5
    assert spec.poses_file == "poses.yaml"
    assert spec.poses["lunge"] == {"left_thigh_flex": -30.0, "left_shin_flex": 40.0,
                                   "right_thigh_flex": 20.0}
    assert spec.initial_pose_name == "lunge" and spec.initial_pose == spec.poses["lunge"]
    assert spec.realtime_info[0].error_reward == S.ErrorReward(tol_min=0.1, tol_max=5.0,
                                                               priority=0.2)
    pos = spec.realtime_positions[0]
    assert pos.min == (-0.5, 0.2, 0.5) and pos.max == (0.5, 0.6, 1.5) and pos.horizontal_only
    assert [r.label for r in spec.rewards] == ["HeadHeightRelFeet", "LeftHandX",
                                              "HeadHeightRelFeet"]
    assert spec.symmetry == {"thighs": "A", "shins": "A", "feet": "none", "arms": "S",
                             "forearms": "none"}
    assert spec.locks == {"head": ("rotation",), "left_foot": ("rotation", "translation")}
    assert spec.termination.allowed_contacts == ("left_foot", "right_foot", "left_hand")
    assert spec.termination.head_below == 0.5 and spec.termination.max_seconds == 12.0
    tr = spec.training
    assert (tr.preset, tr.steps, tr.envs, tr.seed, tr.hidden) == ("walker", 2_000_000, 256, 3,
                                                                  (256, 256))
    assert (tr.learning_rate, tr.entropy_coef, tr.gae_lambda, tr.normalize) == (3e-4, 0.0,
                                                                               0.95, True)
    assert spec.warnings == ()


def test_full_spec_round_trips_through_dump():
    spec = S.load(DATA / "full.yaml")
    text = S.dump(spec)
    again = S.loads(text, spec.base_dir)
    assert again == spec
    assert S.dump(again) == text
    # the user's structure: file references kept, resolved values and defaults left out
    data = yaml.safe_load(text)
    assert data["poses"] == "poses.yaml" and data["initial_pose"] == "lunge"
    assert data["scene"] == {"type": "stairs", "step_height": 0.12, "steps": 6}
    assert data["symmetry"] == {"thighs": "A", "shins": "A", "arms": "S"}
    assert data["locks"] == {"head": ["rotation"], "left_foot": ["rotation", "translation"]}
    assert data["realtime_positions"][0] == {"label": "LeftHand", "min": [-0.5, 0.2, 0.5],
                                             "max": [0.5, 0.6, 1.5], "horizontal_only": True}
    assert "base_dir" not in text and "warnings" not in text
    assert "min: [-0.5, 0.2, 0.5]" in text  # short lists stay on one line


def test_minimal_dump_leaves_defaults_out():
    spec = S.loads(RT)
    assert yaml.safe_load(S.dump(spec)) == {
        "character": "walker",
        "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 3.0}],
    }
    assert S.loads(S.dump(spec)) == spec


def test_inline_poses_and_initial_pose_round_trip():
    spec = S.loads(RT + "poses: {bent: {left_shin_flex: 45}}\n"
                        "initial_pose: {right_shin_flex: 10, spine_flex: -5}\n")
    assert spec.poses == {"bent": {"left_shin_flex": 45.0}}
    assert spec.initial_pose_name is None
    assert spec.initial_pose == {"right_shin_flex": 10.0, "spine_flex": -5.0}
    assert S.loads(S.dump(spec)) == spec


def test_named_builtin_initial_pose_is_resolved():
    spec = S.loads(RT + "initial_pose: crouch\n")
    assert spec.initial_pose_name == "crouch"
    assert spec.initial_pose == WALKER.poses["crouch"]


def test_equality_ignores_base_dir_but_not_content():
    a, b = S.loads(RT, Path("/a")), S.loads(RT, Path("/b"))
    assert a == b
    assert a != S.loads(RT + "physics: {reset_noise_deg: 1.0}\n")


def test_models_are_frozen():
    spec = S.loads(RT)
    with pytest.raises(ValidationError):
        spec.character = "other"
    with pytest.raises(ValidationError):
        spec.physics.sim_dt = 0.01
    with pytest.raises(ValidationError):
        spec.realtime_info[0].max = 9.0
    with pytest.raises(ValidationError):
        spec.termination.max_seconds = 1.0
    assert isinstance(spec.rewards, tuple) and isinstance(spec.realtime_info, tuple)
    term = spec.reward_terms()[0]
    with pytest.raises(AttributeError):
        term.priority = 1.0  # a frozen dataclass


def test_models_validate_on_their_own():
    assert S.Physics(sim_dt=0.002, ctrl_dt=0.02).substeps == 10
    assert S.Scene(type="doors", walls=2).options["walls"] == 2
    with pytest.raises(ValidationError, match="must be greater than tol_min"):
        S.Reward(**reward(tol_min=3.0, tol_max=1.0))
    with pytest.raises(ValidationError, match="unknown key"):
        S.ErrorReward(tol_mn=0.0)


def test_keyword_construction_takes_the_yaml_form():
    spec = S.Spec(realtime_info=[{"label": "CoMVelX", "min": 0, "max": 3}],
                  symmetry={"thighs": "a"}, initial_pose="crouch")
    assert spec == S.loads(RT + "symmetry: {thighs: A}\ninitial_pose: crouch\n")


# --------------------------------------------------------------------------
# Normalization


@pytest.mark.parametrize("written, stored", [
    ("S", "S"), ("s", "S"), ("A", "A"), ("a", "A"), ("none", "none"), ("None", "none"),
    ("null", "none"), ("~", "none"), ("no", "none"),
])
def test_symmetry_values_are_normalized(written, stored):
    spec = S.loads(RT + f"symmetry: {{shins: {written}}}\n")
    assert spec.symmetry == {**dict.fromkeys(WALKER.limb_pairs, "none"), "shins": stored}
    assert list(spec.symmetry) == list(WALKER.limb_pairs)


def test_locks_are_normalized():
    spec = S.loads(RT + "locks: {left_foot: [T, r, translation], head: rotation, chest: [],"
                        " pelvis: [Translation]}\n")
    # canonical kinds in canonical order, bodies in the character's order, empty dropped
    assert spec.locks == {"pelvis": ("translation",), "head": ("rotation",),
                          "left_foot": ("rotation", "translation")}
    assert list(spec.locks) == ["pelvis", "head", "left_foot"]


def test_empty_sections_are_absent_ones():
    spec = S.loads(RT + "rewards:\nsymmetry:\nlocks:\nphysics:\ntraining:\n")
    assert spec == S.loads(RT)


def test_scene_shorthand_and_exponent_numbers():
    spec = S.loads(RT + "scene: doors\ntraining: {learning_rate: 3e-4, steps: 1E6}\n")
    assert spec.scene.type == "doors" and spec.scene.options["walls"] == 3
    assert spec.training.learning_rate == 3e-4 and spec.training.steps == 1_000_000


# --------------------------------------------------------------------------
# Derived reward terms


def test_reward_terms_manual_then_auto():
    spec = S.from_dict({
        "rewards": [reward("CoMVelX", priority=0.1), reward("HeadHeightRelFeet", priority=0.1),
                    reward("CoMVelX", "minimize", 1.0, 2.0, 0.05),
                    reward("CoMVelX", priority=0.05)],
        "realtime_info": [{"label": "PelvisHeight", "min": 0.8, "max": 1.0,
                           "error_reward": {"tol_max": 0.5, "priority": 0.2}}],
        "realtime_positions": [{"label": "LeftHand", "min": [0, 0, 0], "max": [1, 1, 1]}],
    })
    T = S.RewardTerm
    assert spec.reward_terms() == (
        T("CoMVelX", "CoMVelX", "maximize", 0.0, 5.0, 0.1, False, None),
        T("HeadHeightRelFeet", "HeadHeightRelFeet", "maximize", 0.0, 5.0, 0.1, False, None),
        T("CoMVelX#2", "CoMVelX", "minimize", 1.0, 2.0, 0.05, False, None),
        T("CoMVelX#3", "CoMVelX", "maximize", 0.0, 5.0, 0.05, False, None),
        T("PelvisHeightError", "PelvisHeight", "minimize", 0.2, 0.5, 0.2, True,
          ("realtime_info", 0)),
        T("LeftHandError", "LeftHand", "minimize", 0.2, 2.0, 0.3, True,
          ("realtime_positions", 0)),
    )


def test_reward_terms_are_derived_not_stored():
    spec = S.loads(RT)
    assert "reward_terms" not in S.to_dict(spec)
    assert spec.reward_terms() == spec.reward_terms()


# --------------------------------------------------------------------------
# Warnings


def test_warning_reward_on_a_realtime_label():
    spec = S.loads(RT + "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0,"
                        " tol_max: 5, priority: 0.4}]\n")
    assert spec.warnings == (
        "rewards[0] (CoMVelX) acts on the label of realtime_info[0]: the reward drives "
        "CoMVelX toward its tolerance while the real-time target steers it "
        "(the seed's §5.2.2 conflict)",
    )
    assert "warning" not in S.dump(spec) and "conflict" not in S.dump(spec)


def test_other_warnings():
    spec = S.from_dict({
        "realtime_info": [
            {"label": "PelvisHeight", "min": 0.8, "max": 1.0, "period_s": 4,
             "error_reward": {"priority": 0.1}},
            {"label": "PelvisHeight", "min": 0.1, "max": 0.2, "generation": "random_during_episode",
             "interval_s": 12, "error_reward": {"priority": 0.1}},
        ],
        "realtime_positions": [
            {"label": "Pelvis", "min": [-1, 0.5, -9], "max": [1, 1, -8], "horizontal_only": True,
             "generation": "sweep", "interval_s": 1, "error_reward": {"priority": 0.1}},
        ],
        "poses": {"crouch": {"left_shin_flex": 10}},
        "initial_pose": "crouch",
    })
    assert spec.warnings == (
        "realtime_info[0] (PelvisHeight): period_s is ignored unless generation is sweep",
        "realtime_info[1] (PelvisHeight) repeats the label of realtime_info[0]: "
        "two targets steer the same quantity",
        "realtime_info[1] (PelvisHeight): random_during_episode offsets in [0.1, 0.2] never "
        "change sign, so the target drifts without bound",
        "realtime_info[1] (PelvisHeight): interval_s 12.0 >= termination.max_seconds 10.0, "
        "so the target never changes during an episode",
        "realtime_positions[0] (Pelvis): interval_s is ignored unless generation is "
        "random_during_episode",
        "poses.crouch replaces the walker's built-in pose 'crouch'",
    )
    assert spec.initial_pose == {"left_shin_flex": 10.0}  # the spec's pose wins


def test_warning_position_drift_ignores_vertical_when_horizontal_only():
    base = {"label": "Pelvis", "min": [-1, -1, 0.5], "max": [1, 1, 1],
            "generation": "random_during_episode"}
    assert S.from_dict({"realtime_positions": [{**base, "horizontal_only": True}]}).warnings == ()
    assert S.from_dict({"realtime_positions": [base]}).warnings == (
        "realtime_positions[0] (Pelvis): random_during_episode offsets in [0.5, 1.0] along z "
        "never change sign, so the target drifts without bound",)


def test_warning_all_priorities_zero():
    spec = S.from_dict({"rewards": [reward(priority=0.0)]})
    assert spec.warnings == ("rewards: every priority is 0, so the step reward is always 0",)


# --------------------------------------------------------------------------
# Plugins and poses files


def test_plugin_adds_a_label_a_reward_can_use():
    spec = S.loads("plugins: [my_labels.py]\nrewards: [{label: LeftHandX, objective: maximize,"
                   " tol_min: 0, tol_max: 1, priority: 0.5}]\n", DATA)
    from anima import labels

    assert labels.REGISTRY["LeftHandX"].unit == "m"
    assert spec.reward_terms()[0].name == "LeftHandX"
    assert S.loads(S.dump(spec), DATA) == spec


def test_plugin_position_label_is_a_position():
    assert error("plugins: [my_labels.py]\nrewards: [{label: HandsMid, objective: maximize,"
                 " tol_min: 0, tol_max: 1, priority: 0.5}]\n", DATA) == (
        "rewards[0].label: 'HandsMid' is a position label; rewards need a scalar label")


def test_plugin_by_module_name(monkeypatch):
    monkeypatch.syspath_prepend(str(DATA / "modplugins"))
    spec = S.loads("plugins: anima_test_modplugin\nrewards: [{label: ChestHeightFromModule,"
                   " objective: maximize, tol_min: 0, tol_max: 1, priority: 0.5}]\n")
    assert spec.plugins == ("anima_test_modplugin",)


def test_plugin_failures():
    assert error(RT + "plugins: [broken_plugin.py]\n", DATA) == (
        "plugins[0]: could not load 'broken_plugin.py': RuntimeError: boom")
    missing = error(RT + "plugins: [my_labels.py, nope.py]\n", DATA)
    assert missing == f"plugins[1]: could not load 'nope.py': no such file '{DATA / 'nope.py'}'"
    assert error(RT + "plugins: [no_such_module_anima_xyz]\n").startswith(
        "plugins[0]: could not load 'no_such_module_anima_xyz': ModuleNotFoundError")


def test_poses_file(tmp_path):
    spec = S.loads(RT + "poses: poses.yaml\ninitial_pose: reach\n", DATA)
    assert spec.initial_pose == {"left_upper_arm_flex": 90.0, "left_forearm_flex": 10.0}
    assert set(spec.all_poses) == {*WALKER.poses, "lunge", "reach"}
    assert error(RT + "poses: missing.yaml\n", tmp_path) == (
        f"poses: no such file '{tmp_path / 'missing.yaml'}'")
    (tmp_path / "bad.yaml").write_text("a: {left_shin_flex: 200}\n")
    assert error(RT + "poses: bad.yaml\n", tmp_path) == (
        "poses.a.left_shin_flex: must be within the DoF's range [0, 120] degrees (got 200.0)")
    (tmp_path / "broken.yaml").write_text("a: [\n")
    assert error(RT + "poses: broken.yaml\n", tmp_path).startswith(
        "poses: 'broken.yaml': invalid YAML at line 2")
    (tmp_path / "list.yaml").write_text("- a\n")
    assert error(RT + "poses: list.yaml\n", tmp_path) == (
        "poses: 'list.yaml' must hold a mapping of pose names (got a list)")


# --------------------------------------------------------------------------
# Validation messages, one per rule


R0 = "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4}]\n"


@pytest.mark.parametrize("text, message", [
    # unknown keys, at every level
    ("rewardz: []\n" + RT, "rewardz: unknown key (did you mean 'rewards'?)"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, genration: sweep}]\n",
     "realtime_info[0].genration: unknown key (did you mean 'generation'?)"),
    (RT + "physics: {simdt: 0.01}\n", "physics.simdt: unknown key (did you mean 'sim_dt'?)"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, error_reward: {prio: 0.1}}]\n",
     "realtime_info[0].error_reward.prio: unknown key (did you mean 'priority'?)"),
    (RT + "termination: {zzz: 1}\n",
     "termination.zzz: unknown key (known keys: head_below, ground_contact, allowed_contacts,"
     " max_seconds)"),
    (RT + "training: {learning_rat: 0.1}\n",
     "training.learning_rat: unknown key (did you mean 'learning_rate'?)"),
    # labels
    ("rewards: [{label: CoMVelx, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4}]\n",
     "rewards[0].label: unknown label 'CoMVelx' (did you mean 'CoMVelX'?)"),
    ("rewards: [{label: Zorglub, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4}]\n",
     "rewards[0].label: unknown label 'Zorglub' (see `anima labels`)"),
    ("rewards: [{label: LeftHand, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4}]\n",
     "rewards[0].label: 'LeftHand' is a position label; rewards need a scalar label"),
    ("realtime_info: [{label: LeftHand, min: 0, max: 1}]\n",
     "realtime_info[0].label: 'LeftHand' is a position label; realtime_info needs a scalar label"),
    ("realtime_positions: [{label: CoMVelX, min: [0, 0, 0], max: [1, 1, 1]}]\n",
     "realtime_positions[0].label: 'CoMVelX' is a scalar label; realtime_positions need a "
     "position label"),
    # tolerances, priorities
    (R0 + "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4},"
     " {label: CoMVelY, objective: minimize, tol_min: 2.0, tol_max: 0.5, priority: 0.1}]\n", None),
    ("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4},"
     " {label: CoMVelY, objective: minimize, tol_min: 2.0, tol_max: 0.5, priority: 0.1}]\n",
     "rewards[1].tol_max: must be greater than tol_min (got 0.5 <= 2.0)"),
    ("rewards: [{label: CoMVelX, objective: maximize, tol_min: 1, tol_max: 1, priority: 0.4}]\n",
     "rewards[0].tol_max: must be greater than tol_min (got 1.0 <= 1.0)"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, error_reward: {tol_max: 0.1}}]\n",
     "realtime_info[0].error_reward.tol_max: must be greater than tol_min (got 0.1 <= 0.2)"),
    ("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: 1.5}]\n",
     "rewards[0].priority: must be in [0, 1] (got 1.5)"),
    ("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: -0.1}]\n",
     "rewards[0].priority: must be in [0, 1] (got -0.1)"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, error_reward: {priority: 2}}]\n",
     "realtime_info[0].error_reward.priority: must be in [0, 1] (got 2.0)"),
    (RT + "rewards: [{label: CoMVelY, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.4},"
     " {label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 5, priority: 0.5}]\n",
     "rewards: priorities sum to 1.2 (> 1), auto error terms included"),
    ("{}\n", "rewards: nothing to learn: add a reward or a real-time item"),
    ("rewards: []\nrealtime_info: []\n", "rewards: nothing to learn: add a reward or a real-time item"),
    ("rewards: [{label: CoMVelX, objective: maximise, tol_min: 0, tol_max: 5, priority: 0.4}]\n",
     "rewards[0].objective: must be one of 'maximize', 'minimize' (got 'maximise'; did you mean "
     "'maximize'?)"),
    ("rewards: [{label: CoMVelX, tol_min: 0, tol_max: 5, priority: 0.4}]\n",
     "rewards[0].objective: required key missing"),
    # ranges of real-time items
    ("realtime_info: [{label: CoMVelX, min: 0.5, max: 0.1}]\n",
     "realtime_info[0].max: must be >= min (got 0.1 < 0.5)"),
    ("realtime_positions: [{label: LeftHand, min: [0, 0, 0.5], max: [1, 1, 0.1]}]\n",
     "realtime_positions[0].max[2]: must be >= min[2] (got 0.1 < 0.5)"),
    ("realtime_positions: [{label: LeftHand, min: [0, 0], max: [1, 1, 1]}]\n",
     "realtime_positions[0].min: must be a list of 3 numbers (got 2)"),
    ("realtime_positions: [{label: LeftHand, min: [0, x, 0], max: [1, 1, 1]}]\n",
     "realtime_positions[0].min[1]: must be a number (got 'x')"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, generation: swep}]\n",
     "realtime_info[0].generation: must be one of 'random_at_episode_start', 'sweep', "
     "'random_during_episode' (got 'swep'; did you mean 'sweep'?)"),
    ("realtime_info: [{label: CoMVelX, min: 0, max: 3, period_s: 0}]\n",
     "realtime_info[0].period_s: must be > 0 (got 0.0)"),
    ("realtime_positions: [{label: LeftHand, min: [0, 0, 0], max: [1, 1, 1],"
     " horizontal_only: maybe}]\n",
     "realtime_positions[0].horizontal_only: must be true or false (got 'maybe')"),
    # symmetry, locks, bodies
    (RT + "symmetry: {thighs: X}\n", "symmetry.thighs: must be S, A or none (got 'X')"),
    (RT + "symmetry: {thighs: 1}\n", "symmetry.thighs: must be S, A or none (got 1)"),
    (RT + "symmetry: {thigh: A}\n", "symmetry.thigh: unknown limb pair (did you mean 'thighs'?)"),
    (RT + "symmetry: {tail: A}\n", "symmetry.tail: unknown limb pair (the walker's pairs: thighs,"
     " shins, feet, arms, forearms)"),
    (RT + "symmetry: [A]\n", "symmetry: must be a mapping (got a list)"),
    (RT + "locks: {hed: [rotation]}\n", "locks.hed: unknown body (did you mean 'head'?)"),
    (RT + "locks: {head: [rotation, spin]}\n",
     "locks.head[1]: unknown lock kind 'spin' (use rotation or translation, or R / T)"),
    (RT + "locks: {head: [rot]}\n", "locks.head[0]: unknown lock kind 'rot' (did you mean "
     "'rotation'?)"),
    (RT + "locks: {head: 5}\n", "locks.head: must be a list of rotation / translation (got 5)"),
    (RT + "termination: {allowed_contacts: [left_foot, left_fot]}\n",
     "termination.allowed_contacts[1]: unknown body 'left_fot' (did you mean 'left_foot'?)"),
    (RT + "termination: {max_seconds: 0}\n", "termination.max_seconds: must be > 0 (got 0.0)"),
    # poses
    (RT + "initial_pose: crouh\n", "initial_pose: unknown pose 'crouh' (did you mean 'crouch'?)"),
    (RT + "initial_pose: zzz\n",
     "initial_pose: unknown pose 'zzz' (known: stand, crouch, arms_forward, run_ready)"),
    (RT + "initial_pose: 5\n",
     "initial_pose: must be a pose name or a mapping of DoF name to degrees (got 5)"),
    (RT + "initial_pose: {left_shin_flex: 130}\n",
     "initial_pose.left_shin_flex: must be within the DoF's range [0, 120] degrees (got 130.0)"),
    (RT + "initial_pose: {left_shin_flex: -1}\n",
     "initial_pose.left_shin_flex: must be within the DoF's range [0, 120] degrees (got -1.0)"),
    (RT + "poses: {p: {left_thig_flex: 10}}\n",
     "poses.p.left_thig_flex: unknown DoF (did you mean 'left_thigh_flex'?)"),
    (RT + "poses: {p: {left_thigh_flex: ten}}\n",
     "poses.p.left_thigh_flex: must be a number (got 'ten')"),
    (RT + "poses: {p: 5}\n", "poses.p: must be a mapping (got 5)"),
    (RT + "poses: {p: {}}\ninitial_pose: q\n",
     "initial_pose: unknown pose 'q' (known: stand, crouch, arms_forward, run_ready, p)"),
    # numbers and types
    (RT + "physics: {sim_dt: fast}\n", "physics.sim_dt: must be a number (got 'fast')"),
    (RT + "physics: {sim_dt: true}\n", "physics.sim_dt: must be a number (got true)"),
    (RT + "physics: {sim_dt: .nan}\n", "physics.sim_dt: must be a finite number (got nan)"),
    (RT + "physics: {sim_dt: .inf}\n", "physics.sim_dt: must be a finite number (got inf)"),
    (RT + "physics: {sim_dt: -0.001}\n", "physics.sim_dt: must be >= 0.0001 (got -0.001)"),
    (RT + "physics: {sim_dt: 0.01, ctrl_dt: 0.025}\n",
     "physics.ctrl_dt: must be a whole multiple of sim_dt (got 0.025 / 0.01 = 2.5)"),
    (RT + "physics: {sim_dt: 0.01, ctrl_dt: 0.005}\n",
     "physics.ctrl_dt: must be a whole multiple of sim_dt (got 0.005 / 0.01 = 0.5)"),
    (RT + "physics: {backend: gpu}\n", "physics.backend: must be one of 'cpu', 'mjx' (got 'gpu')"),
    (RT + "physics: {reset_noise_deg: -1}\n", "physics.reset_noise_deg: must be >= 0 (got -1.0)"),
    (RT + "physics: 5\n", "physics: must be a mapping (got 5)"),
    ("rewards: {label: CoMVelX}\n", "rewards: must be a list (got a mapping)"),
    ("rewards: [CoMVelX]\n", "rewards[0]: must be a mapping (got 'CoMVelX')"),
    ("realtime_info: [{label: 5, min: 0, max: 1}]\n",
     "realtime_info[0].label: must be a string (got 5)"),
    ("realtime_info: [{label: CoMVelX, min: [0], max: 1}]\n",
     "realtime_info[0].min: must be a number (got a list)"),
    (RT + "training: {steps: 2.5}\n", "training.steps: must be an integer (got 2.5)"),
    (RT + "training: {steps: 0}\n", "training.steps: must be in [1, 1,000,000,000,000] (got 0)"),
    (RT + "training: {envs: true}\n", "training.envs: must be an integer (got true)"),
    (RT + "training: {gamma: 1.5}\n", "training.gamma: must be in (0, 1] (got 1.5)"),
    (RT + "training: {gae_lambda: 0}\n", "training.gae_lambda: must be in (0, 1] (got 0.0)"),
    (RT + "training: {entropy_coef: -0.1}\n", "training.entropy_coef: must be >= 0 (got -0.1)"),
    (RT + "training: {hidden: [512, 0]}\n", "training.hidden[1]: must be in [1, 4,096] (got 0)"),
    (RT + "training: {hidden: []}\n", "training.hidden: must list at least one layer size"),
    (RT + "training: {hidden: 512}\n", "training.hidden: must be a list (got 512)"),
    (RT + "training: {preset: slow}\n",
     "training.preset: must be one of 'fast', 'walker' (got 'slow')"),
    (RT + "training: {normalize: 1}\n", "training.normalize: must be true or false (got 1)"),
    # character and scene
    (RT + "character: walkr\n", "character: unknown character 'walkr' (did you mean 'walker'?); or name a descriptor file (.yaml)"),
    (RT + "character: 3\n", "character: must be a string (got 3)"),
    (RT + "scene: {type: stair}\n", "scene.type: unknown scene type 'stair' (did you mean 'stairs'?)"),
    (RT + "scene: {type: moon}\n", "scene.type: unknown scene type 'moon' (known: flat, stairs, doors)"),
    (RT + "scene: {type: stairs, stepheight: 0.1}\n",
     "scene.stepheight: unknown key (did you mean 'step_height'?)"),
    (RT + "scene: {type: stairs, walls: 2}\n",
     "scene.walls: unknown key (an option of scene 'doors', not 'stairs')"),
    (RT + "scene: {step_height: 0.1}\n",
     "scene.step_height: unknown key (an option of scene 'stairs', not 'flat')"),
    (RT + "scene: {zzz: 0.1}\n", "scene.zzz: unknown key (scene 'flat' has no options)"),
    (RT + "scene: {type: stairs, steps: 2.5}\n", "scene.steps: must be an integer (got 2.5)"),
    (RT + "scene: {type: stairs, step_height: high}\n",
     "scene.step_height: must be a number (got 'high')"),
    # a key with a line break, or an empty one, is quoted: the message stays one line
    (RT + 'scene: {"\\n": 1}\n', "scene.'\\n': unknown key (scene 'flat' has no options)"),
    (RT + 'scene: {"": 1}\n', "scene.'': unknown key (scene 'flat' has no options)"),
])
def test_error_messages(text, message):
    if message is None:  # a duplicate key: YAML reports it first
        assert error(text).startswith("invalid YAML at line 2, column 1: duplicate key 'rewards'")
        return
    assert error(text) == message


def test_scene_range_errors_name_the_option():
    with pytest.raises(S.SpecError) as info:
        S.loads(RT + "scene: {type: stairs, steps: 0}\n")
    assert info.value.path == "scene.steps"


def test_first_error_is_reported_in_section_order():
    text = ("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5, priority: 7}]\n"
            "physics: {sim_dt: fast}\nsymmetry: {thighs: X}\n")
    assert error(text) == "physics.sim_dt: must be a number (got 'fast')"


# --------------------------------------------------------------------------
# The file as a whole


def test_error_object():
    with pytest.raises(S.SpecError) as info:
        S.loads(RT + "physics: {sim_dt: fast}\n")
    err = info.value
    assert isinstance(err, ValueError)
    assert (err.path, err.rule) == ("physics.sim_dt", "must be a number (got 'fast')")
    assert str(err) == f"{err.path}: {err.rule}" and "\n" not in str(err)


@pytest.mark.parametrize("text, message", [
    ("", "the spec is empty: expected a mapping of sections (at least a reward or a real-time item)"),
    ("# only a comment\n",
     "the spec is empty: expected a mapping of sections (at least a reward or a real-time item)"),
    ("- rewards\n", "the top level must be a mapping of sections (got a list)"),
    ("just words\n", "the top level must be a mapping of sections (got 'just words')"),
    ("rewards: [\n", "invalid YAML at line 2, column 1: expected the node content, but found "
     "'<stream end>'"),
    ("physics:\n  sim_dt: 0.01\n bad: 1\n", None),
    (RT + "physics: {}\nphysics: {}\n", "invalid YAML at line 3, column 1: duplicate key 'physics'"),
])
def test_file_level_errors(text, message):
    with pytest.raises(S.SpecError) as info:
        S.loads(text)
    assert info.value.path == ""
    assert "\n" not in str(info.value)
    if message is None:
        assert str(info.value).startswith("invalid YAML at line 3")
    else:
        assert str(info.value) == message == info.value.rule


def test_missing_file(tmp_path):
    with pytest.raises(S.SpecError) as info:
        S.load(tmp_path / "nope.yaml")
    assert str(info.value) == f"no such file '{tmp_path / 'nope.yaml'}'"
    assert info.value.path == ""


def test_base_dir_is_not_a_spec_key():
    with pytest.raises(S.SpecError) as info:
        S.from_dict({"base_dir": "/tmp", "realtime_info": [{"label": "CoMVelX", "min": 0, "max": 1}]})
    assert info.value.path == "base_dir" and info.value.rule.startswith("unknown key")


# --------------------------------------------------------------------------
# Properties

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
fast = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def valid_rewards(draw):
    n = draw(st.integers(1, 4))
    weights = draw(st.lists(st.integers(0, 100), min_size=n, max_size=n))
    scale = draw(st.integers(max(sum(weights), 1), 400))
    out = []
    for w in weights:
        lo = draw(finite)
        hi = draw(st.floats(lo, 2e6, allow_nan=False, exclude_min=True))
        if not hi > lo:
            hi = lo + 1.0
        out.append(reward(draw(st.sampled_from(["CoMVelX", "HeadHeight", "AngVelSumMag"])),
                          draw(st.sampled_from(["maximize", "minimize"])), lo, hi, w / scale))
    return out


@fast
@given(valid_rewards())
def test_any_valid_rewards_load(rewards):
    spec = S.from_dict({"rewards": rewards})
    terms = spec.reward_terms()
    assert [(t.label, t.objective, t.tol_min, t.tol_max, t.priority) for t in terms] == [
        (r["label"], r["objective"], r["tol_min"], r["tol_max"], r["priority"]) for r in rewards]
    assert math.fsum(t.priority for t in terms) <= 1 + 1e-9
    assert len({t.name for t in terms}) == len(terms)
    assert S.loads(S.dump(spec)) == spec


@fast
@given(finite, finite, st.integers(0, 5))
def test_tol_min_not_below_tol_max_gives_exactly_the_tol_max_message(a, b, index):
    tol_min, tol_max = max(a, b), min(a, b)
    rewards = [reward(priority=0.1) for _ in range(index)]
    rewards.append(reward(tol_min=tol_min, tol_max=tol_max, priority=0.1))
    with pytest.raises(S.SpecError) as info:
        S.from_dict({"rewards": rewards})
    assert str(info.value) == (f"rewards[{index}].tol_max: must be greater than tol_min "
                               f"(got {float(tol_max)!r} <= {float(tol_min)!r})")


@fast
@given(st.lists(st.integers(1, 100), min_size=1, max_size=4), st.integers(0, 3))
def test_priorities_above_one_are_rejected_with_the_sum(weights, n_items):
    # priorities (in hundredths) of the rewards plus 0.3 per real-time item
    total = sum(weights) + 30 * n_items
    data = {"rewards": [reward(priority=w / 100) for w in weights],
            "realtime_info": [{"label": "CoMVelX", "min": 0, "max": 1}] * n_items}
    if total <= 100:
        assert len(S.from_dict(data).reward_terms()) == len(weights) + n_items
    else:
        with pytest.raises(S.SpecError) as info:
            S.from_dict(data)
        assert str(info.value) == (f"rewards: priorities sum to {total / 100:g} (> 1), "
                                   "auto error terms included")


@st.composite
def valid_specs(draw):
    data: dict = {}
    items = draw(st.lists(st.fixed_dictionaries(
        {"label": st.sampled_from(["CoMVelX", "PelvisHeight"]), "min": st.just(0.0)},
        optional={"generation": st.sampled_from(S.GENERATIONS),
                  "error_reward": st.fixed_dictionaries({}, optional={"priority": st.just(0.1)})}),
        max_size=2))
    for it in items:
        it["max"] = draw(st.floats(0, 10))
    if items:
        data["realtime_info"] = items
    if draw(st.booleans()):
        data["realtime_positions"] = [{"label": "RightHand", "min": [0, 0, 0], "max": [1, 1, 1],
                                       "horizontal_only": draw(st.booleans()),
                                       "error_reward": {"priority": 0.05}}]
    data["rewards"] = [reward("HeadHeightRelFeet", priority=0.1)] * draw(st.integers(0 if items else 1, 2))
    data["symmetry"] = draw(st.dictionaries(st.sampled_from(list(WALKER.limb_pairs)),
                                            st.sampled_from(["S", "A", "none", "s", "a", None])))
    data["locks"] = draw(st.dictionaries(st.sampled_from(list(WALKER.bodies)),
                                         st.lists(st.sampled_from(["R", "T", "rotation"]), max_size=2)))
    if draw(st.booleans()):
        data["scene"] = {"type": "stairs", "steps": draw(st.integers(1, 20))}
    if draw(st.booleans()):
        data["initial_pose"] = draw(st.sampled_from(list(WALKER.poses)))
    if draw(st.booleans()):
        data["termination"] = {"head_below": draw(st.one_of(st.none(), st.floats(0, 2))),
                               "allowed_contacts": ["left_foot"]}
    if draw(st.booleans()):
        data["physics"] = {"sim_dt": 0.002, "ctrl_dt": 0.002 * draw(st.integers(1, 20))}
    return data


@fast
@given(valid_specs())
def test_any_valid_spec_round_trips(data):
    spec = S.from_dict(data)
    text = S.dump(spec)
    assert S.loads(text) == spec
    assert S.dump(S.loads(text)) == text
    assert set(spec.symmetry) == set(WALKER.limb_pairs)
    assert all(kinds and list(kinds) == sorted(set(kinds)) for kinds in spec.locks.values())
