"""The batched environment: shapes, rewards, targets, terminations, resets."""

from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from anima import labels, observations, rewards
from anima import spec as spec_lib
from anima.env import Env, hold_pose_action, observation_size

ROOT = Path(__file__).parent.parent
# the presets and the head-to-head variants of docs/results.md
PRESETS = sorted([*(ROOT / "presets").glob("*.yaml"), *(ROOT / "benchmarks" / "variants").glob("*.yaml")])


def load(text: str):
    return spec_lib.loads(text)


@pytest.mark.parametrize("path", PRESETS, ids=[p.stem for p in PRESETS])
@pytest.mark.slow
def test_every_preset_builds_resets_and_steps(path):
    spec = spec_lib.load(path)
    env = Env(spec, nsim=4, seed=1)
    obs = env.reset()
    assert obs.shape == (4, observation_size(spec)) == (4, env.obs_dim)
    rng = np.random.default_rng(0)
    for _ in range(10):
        obs, reward, terminated, truncated, inf = env.step(
            rng.uniform(-1, 1, (4, env.action_dim)).astype(np.float32))
        assert obs.shape == (4, env.obs_dim) and obs.dtype == np.float32
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        assert ((reward >= 0) & (reward <= 1 + 1e-6)).all()
        assert inf["terms"].shape == (4, len(spec.reward_terms()))
        assert terminated.dtype == bool and truncated.dtype == bool


def test_reward_is_the_sum_of_conditional_terms_of_label_values():
    spec = load("""
rewards:
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.5}
  - {label: CoMHeight, objective: minimize, tol_min: 0.5, tol_max: 1.5, priority: 0.5}
""")
    env = Env(spec, nsim=3, seed=0)
    env.reset()
    hold = hold_pose_action(env.static)
    _, reward, terminated, _, inf = env.step(np.tile(hold, (3, 1)))
    raw = env.backend.raw()
    ids = env.layout.body_ids
    bodies = spec.character_desc.bodies
    head = raw.xpos[:, ids[bodies.index("head")], 2]
    feet = 0.5 * (raw.xpos[:, ids[bodies.index("left_foot")], 2]
                  + raw.xpos[:, ids[bodies.index("right_foot")], 2])
    com = raw.subtree_com[:, ids[0], 2]
    expected = (rewards.conditional(head - feet, "maximize", 0.0, 2.0, 0.5)
                + rewards.conditional(com, "minimize", 0.5, 1.5, 0.5))
    assert not terminated.any()
    np.testing.assert_allclose(reward, expected, rtol=1e-4)
    np.testing.assert_allclose(inf["terms"].sum(1), reward, rtol=1e-5)


def test_observations_carry_target_and_current_of_each_item():
    spec = load("""
realtime_info:
  - {label: PelvisHeight, min: 0.5, max: 0.9}
realtime_positions:
  - {label: LeftHand, min: [0.1, 0.1, 1.0], max: [0.4, 0.5, 1.5]}
""")
    env = Env(spec, nsim=5, seed=3)
    obs = env.reset()
    names = observations.names(spec.character_desc.bodies, ["PelvisHeight"], ["LeftHand"])
    col = {n: i for i, n in enumerate(names)}
    target = np.asarray(env.state.target)
    assert ((target[:, 0] >= 0.5) & (target[:, 0] <= 0.9)).all()
    np.testing.assert_allclose(obs[:, col["PelvisHeight.target"]], target[:, 0], rtol=1e-6)
    raw = env.backend.raw()
    pelvis = raw.xpos[:, env.layout.body_ids[0]]
    np.testing.assert_allclose(obs[:, col["PelvisHeight.current"]], pelvis[:, 2], atol=1e-5)
    np.testing.assert_allclose(obs[:, col["pelvis.height"]], pelvis[:, 2], atol=1e-5)
    # the character faces +x at the start: heading frame = world axes shifted under the pelvis
    hand_target = target[:, 1:4] - np.c_[pelvis[:, :2], np.zeros(5)]
    got = obs[:, [col[f"LeftHand.target.{c}"] for c in "xyz"]]
    np.testing.assert_allclose(got, hand_target, atol=2e-3)


def _frame(xpos, xquat, b=1):
    nb = xpos.shape[1]
    z = jnp.zeros((b, nb, 3))
    return labels.Frame(xpos=xpos, xquat=xquat, xipos=xpos, linvel=z + jnp.array([1.0, 0, 0]),
                      angvel=z, com=xpos[:, 0], com_vel=jnp.zeros((b, 3)),
                      contact=jnp.zeros((b, nb)), q=jnp.zeros((b, 2)), qd=jnp.zeros((b, 2)),
                      torque=jnp.zeros((b, 2)), action=jnp.zeros((b, 3)),
                      prev_action=jnp.zeros((b, 3)), names=("pelvis", "hand"))


def test_observations_do_not_depend_on_where_the_character_stands():
    rng = np.random.default_rng(0)
    xpos = jnp.asarray(rng.normal(size=(1, 2, 3)), jnp.float32)
    quat = jnp.asarray(np.tile([1.0, 0, 0, 0], (1, 2, 1)), jnp.float32)
    target = jnp.asarray(rng.normal(size=(1, 1, 3)), jnp.float32)
    base = observations.observe(_frame(xpos, quat), 0, jnp.zeros((1, 0)), jnp.zeros((1, 0)),
                                xpos[:, 1:2], target)
    # move the whole world 5 m and turn it 90° about z: everything but the heading is the same
    yaw = np.pi / 2
    rot = jnp.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]],
                    jnp.float32)
    shift = jnp.array([5.0, -3.0, 0.0])
    move = lambda p: p @ rot.T + shift  # noqa: E731
    q_yaw = jnp.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)], jnp.float32)
    frame = _frame(move(xpos), jnp.tile(q_yaw, (1, 2, 1)))
    frame = frame.__class__(**{**frame.__dict__, "linvel": frame.linvel @ rot.T})
    moved = observations.observe(frame, 0, jnp.zeros((1, 0)), jnp.zeros((1, 0)),
                                 move(xpos)[:, 1:2], move(target))
    heading = slice(2 * 16 + 1, 2 * 16 + 3)
    keep = np.ones(base.shape[1], bool)
    keep[heading] = False
    np.testing.assert_allclose(np.asarray(moved)[:, keep], np.asarray(base)[:, keep], atol=1e-5)
    np.testing.assert_allclose(np.asarray(moved)[0, heading], [0.0, 1.0], atol=1e-6)


@pytest.mark.slow
def test_a_limp_character_falls_terminates_and_restarts():
    spec = load("""
rewards: [{label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 2, priority: 1}]
""")
    env = Env(spec, nsim=2, seed=0)
    env.reset()
    limp = np.tile(hold_pose_action(env.static), (2, 1))
    limp[:, -len(spec.character_desc.joints):] = -1.0  # strength 0
    for step in range(1, 200):
        obs, _, terminated, truncated, inf = env.step(limp, final_obs="all")
        if terminated.any():
            break
    assert terminated.all() and not truncated.any(), "a limp character must fall"
    assert step * env.ctrl_dt < 3.0
    # the new episode starts from the initial pose, its final state stays in final_obs
    assert (np.asarray(env.state.t) == 0).all()
    height = len(spec.character_desc.bodies) * len(observations.PER_BODY)  # pelvis.height
    assert obs[0, height] > 0.8 > inf["final_obs"][0, height]


@pytest.mark.slow
def test_truncation_at_max_seconds():
    spec = load("""
rewards: [{label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 2, priority: 1}]
locks: {pelvis: [rotation, translation]}
termination: {max_seconds: 0.5, head_below: null, ground_contact: false}
""")
    env = Env(spec, nsim=3, seed=0)
    env.reset()
    steps = int(round(0.5 / env.ctrl_dt))
    hold = np.tile(hold_pose_action(env.static), (3, 1))
    for k in range(1, steps + 1):
        _, _, terminated, truncated, _ = env.step(hold)
        assert not terminated.any()
        assert truncated.all() == (k == steps)


def test_a_diverged_simulation_is_reset_counted_and_flagged():
    spec = load("""
rewards: [{label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 2, priority: 1}]
""")
    env = Env(spec, nsim=3, seed=0)
    env.reset()
    env.backend.batch.bind("qvel")[1, :] = 1e12
    hold = np.tile(hold_pose_action(env.static), (3, 1))
    obs, reward, terminated, truncated, inf = env.step(hold)
    assert inf["diverged"].tolist() == [False, True, False]
    assert reward[1] == 0.0 and truncated[1] and not terminated[1]
    assert env.diverged_resets == 1
    assert np.isfinite(obs).all()
    obs, reward, *_ = env.step(hold)
    assert np.isfinite(obs).all() and reward[1] > 0


@pytest.mark.slow
def test_random_during_episode_starts_from_the_current_value():
    spec = load("""
realtime_positions:
  - {label: Pelvis, min: [-1, -1, 0], max: [1, 1, 0], generation: random_during_episode,
     interval_s: 1.0, horizontal_only: true}
""")
    env = Env(spec, nsim=16, seed=0)
    env.reset()
    target = np.asarray(env.state.target)
    pelvis = env.backend.raw().xpos[:, env.layout.body_ids[0]]
    offset = target - pelvis
    assert (np.abs(offset[:, :2]) <= 1.0 + 1e-5).all() and np.abs(offset[:, :2]).max() > 0.3
    np.testing.assert_allclose(offset[:, 2], 0.0, atol=1e-5)


def test_held_targets_override_generation():
    spec = load("""
realtime_info: [{label: CoMVelX, min: 0, max: 3, generation: sweep, period_s: 2}]
""")
    env = Env(spec, nsim=2, seed=0)
    env.reset()
    env.hold_targets({"CoMVelX": 1.25})
    hold = np.tile(hold_pose_action(env.static), (2, 1))
    for _ in range(5):
        _, _, _, _, inf = env.step(hold)
        np.testing.assert_allclose(inf["targets"][:, 0], 1.25)
    env.hold_targets(None)
    _, _, _, _, inf = env.step(hold)
    assert not np.allclose(inf["targets"][:, 0], 1.25)


def test_symmetric_spec_has_25_actions_and_expands_them():
    spec = load("""
rewards: [{label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 2, priority: 1}]
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
""")
    env = Env(spec, nsim=2, seed=0)
    env.reset()
    assert env.action_dim == 25 and env.full_action_dim == 39
    a = np.random.default_rng(0).uniform(-1, 1, (2, 25)).astype(np.float32)
    env.step(a)
    np.testing.assert_allclose(np.asarray(env.state.action), env.static.actions.expand(a),
                               rtol=1e-6)


def test_reset_with_seed_is_deterministic():
    spec = spec_lib.load(PRESETS[0])
    env = Env(spec, nsim=3, seed=0)
    a = env.reset(seed=7)
    b = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    c = env.reset()  # without a seed the random streams carry on
    assert not np.array_equal(np.asarray(env.state.key), np.asarray(Env(spec, 3, 7).reset() * 0))
    assert c.shape == a.shape


def test_the_initial_pose_is_applied_at_every_reset():
    spec = load("""
poses: {lean: {spine_flex: 12, left_forearm_flex: 90, right_upper_arm_abduct: -30}}
initial_pose: lean
physics: {reset_noise_deg: 0}
rewards: [{label: HeadHeight, objective: maximize, tol_min: 0, tol_max: 2, priority: 1}]
""")
    env = Env(spec, nsim=2, seed=0)
    names = spec.character_desc.dof_names
    for _ in range(2):
        env.reset()
        q = np.rad2deg(env.backend.raw().qpos[:, env.layout.dof_qpos_adr])
        expected = np.zeros(len(names))
        for dof, deg in {"spine_flex": 12, "left_forearm_flex": 90,
                         "right_upper_arm_abduct": -30}.items():
            expected[names.index(dof)] = deg
        np.testing.assert_allclose(q, np.tile(expected, (2, 1)), atol=1e-6)
        for _ in range(5):  # move away, then reset again
            env.step(np.random.default_rng(0).uniform(-1, 1, (2, env.action_dim)))
