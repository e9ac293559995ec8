"""The MJX backend (on the CPU here): same observations and trajectories as the CPU
backend, per-simulation strength and resets, check-time refusals, on-device training.

MJX compiles slowly on a CPU (about a minute per function on 2 busy cores), so
each test builds as few MJX functions as it can, and the compiled code is shared
on disk (the JAX persistent cache, under .pytest_cache) across runs of this file.
"""

import json
import sys
from pathlib import Path

import jax
import mujoco
import numpy as np
import pytest

from anima import episodes
from anima import spec as spec_lib
from anima.cli import main
from anima.env import Env, hold_pose_action
from anima.physics import mjx as mjx_lib

from _runs import train_as_a_fresh_process

ROOT = Path(__file__).parent.parent

pytestmark = [
    pytest.mark.slow,  # MJX compiles for minutes on a CPU
    pytest.mark.usefixtures("mjx_compilation_cache"),
    pytest.mark.skipif(mjx_lib.import_error() is not None, reason=str(mjx_lib.import_error())),
]


@pytest.fixture(autouse=True)
def lowered_as_in_a_fresh_process():
    """Each test starts from cleared trace caches, so a test that builds what an earlier one
    compiled (STAND's step at 4 characters, the reaching task's rollout) finds it in the
    persistent cache (why: ``_runs.train_as_a_fresh_process``)."""
    jax.clear_caches()


# Standing on PD alone, with one lock of each kind MuJoCo builds: the pelvis's
# translation (connect), the chest's rotation (a weld to a phantom) and, under
# it, the head's (its joints frozen: joint equalities). The feet touch the ground.
STAND = {
    "character": "walker",
    "initial_pose": "stand",
    "locks": {"pelvis": ["translation"], "chest": ["rotation"], "head": ["rotation"]},
    "rewards": [{"label": "HeadHeightRelFeet", "objective": "maximize", "tol_min": 0.0,
                 "tol_max": 2.0, "priority": 0.5}],
    "realtime_positions": [{"label": "LeftHand", "min": [0.1, 0.1, 0.9], "max": [0.5, 0.5, 1.5],
                            "generation": "random_at_episode_start"}],
    "termination": {"head_below": None, "ground_contact": False, "max_seconds": 10.0},
}

# The on-device training test reuses tests/test_train.py's reaching task (both
# hands to targets, every other body locked) with a smaller learner (2×128, 64
# characters × 16 steps): MJX on the CPU runs it at about 1,000 decisions/s.


def _reach_small():
    sys.path.insert(0, str(Path(__file__).parent))
    from test_train import REACH

    return {**REACH, "training": {"preset": "fast", "gamma": 0.95, "envs": 64, "unroll": 16,
                                  "batch_size": 256, "hidden": [128, 128], "epochs": 4}}


# -- what MJX lacks is said at check time --------------------------------------------

def test_every_scene_and_lock_kind_is_supported():
    from anima import characters
    WALKER = characters.get("walker")
    from anima.physics.model import build

    locks = {"pelvis": ["translation"], "chest": ["rotation"], "head": ["rotation"],
             "left_foot": ["rotation", "translation"]}
    for scene in ("flat", "stairs", "doors"):
        model, _ = build(WALKER, scene=scene, locks=locks)
        kinds = {int(k) for k in (mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD,
                                  mujoco.mjtEq.mjEQ_JOINT)}
        assert set(model.eq_type.tolist()) == kinds
        assert mjx_lib.unsupported(model) == [], scene


def test_a_model_mjx_cannot_simulate_is_named():
    model = mujoco.MjModel.from_xml_string("""
<mujoco><option density="1.2" integrator="implicitfast"/>
  <worldbody><body><freejoint/><geom type="sphere" size="0.1"/></body></worldbody></mujoco>""")
    problems = mjx_lib.unsupported(model)
    assert len(problems) == 1 and "fluid drag" in problems[0]


def test_check_refuses_an_mjx_spec_with_a_feature_mjx_lacks(tmp_path, capsys, monkeypatch):
    path = tmp_path / "s.yaml"
    path.write_text(spec_lib.dump(spec_lib.from_dict({**STAND, "physics": {"backend": "mjx"}})))
    assert main(["check", str(path)]) == 0
    monkeypatch.setattr(mjx_lib, "spec_problems", lambda spec: ["no collision function for X"])
    capsys.readouterr()
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "physics.backend mjx: no collision function for X" in err
    # a CPU spec is checked for MJX only when asked
    path.write_text(spec_lib.dump(spec_lib.from_dict(STAND)))
    assert main(["check", str(path)]) == 0
    assert main(["check", str(path), "--backend", "mjx"]) == 2


# -- parity with the CPU backend ----------------------------------------------------

def _frame_arrays(env):
    raw = env.backend.raw()
    ids = env.layout.body_ids
    return {"qpos": np.asarray(raw.qpos, float), "qvel": np.asarray(raw.qvel, float),
            "xpos": np.asarray(raw.xpos, float)[:, ids],
            "contact": np.asarray(raw.sensordata, float)[:, env.layout.contact_adr] > 0}


def test_same_observations_at_reset_and_close_trajectories_over_one_second():
    """Four characters from the same noisy initial states, strengths 1, 0.5, 0 and 1,
    PD targets holding the initial pose for 1 s (40 control steps)."""
    spec = spec_lib.from_dict(STAND)
    n = 4
    cpu, gpu = Env(spec, n, seed=3), Env(spec, n, seed=3, backend="mjx")
    obs_c, obs_m = cpu.reset(), gpu.reset()
    np.testing.assert_allclose(obs_m, obs_c, atol=1e-4)
    a0, b0 = _frame_arrays(cpu), _frame_arrays(gpu)
    np.testing.assert_allclose(b0["qpos"], a0["qpos"], atol=1e-6)
    np.testing.assert_array_equal(b0["contact"], a0["contact"])

    hold = hold_pose_action(cpu.static)
    actions = np.tile(hold, (n, 1))
    nj = len(spec.character_desc.joints)
    actions[:, -nj:] = np.array([1.0, 0.0, -1.0, 1.0])[:, None]  # strength (a + 1) / 2
    worst = {"xpos": 0.0, "q": 0.0, "obs": 0.0, "reward": 0.0}
    contacts_agree = []
    dofs = cpu.layout.dof_qpos_adr
    held = np.array([0, 1, 3])  # PD-held; the limp one (2) flops chaotically, compared apart
    limp_q = 0.0
    for _ in range(40):
        o_c, r_c, *_, i_c = cpu.step(actions)
        o_m, r_m, *_, i_m = gpu.step(actions)
        a, b = _frame_arrays(cpu), _frame_arrays(gpu)
        worst["xpos"] = max(worst["xpos"], np.abs(a["xpos"] - b["xpos"])[held].max())
        dq = np.abs(a["qpos"][:, dofs] - b["qpos"][:, dofs])
        worst["q"] = max(worst["q"], dq[held].max())
        limp_q = max(limp_q, dq[2].max())
        worst["obs"] = max(worst["obs"], np.abs(o_c - o_m)[held].max())
        worst["reward"] = max(worst["reward"], np.abs(r_c - r_m)[held].max())
        contacts_agree.append((a["contact"] == b["contact"])[held].mean())
        assert not i_m["diverged"].any()
    print("worst differences over 1 s (PD-held):", worst, "contacts agree:",
          np.mean(contacts_agree), "limp character's worst joint difference:", limp_q)
    # after 1 s: within 1 cm and 0.03 rad everywhere (float32 against float64; measured
    # 6 mm and 0.017 rad), rewards within 0.005; ground contacts alike (a flag may flip
    # for a step where a foot grazes the floor)
    assert worst["xpos"] < 1e-2 and worst["q"] < 3e-2 and worst["reward"] < 5e-3, worst
    assert np.mean(contacts_agree) > 0.97, contacts_agree
    # strength is per simulation: torques within strength x limit; the limp one sags
    limit = cpu.layout.torque_limit[cpu.layout.dof_joint]
    for env in (cpu, gpu):
        torque = np.abs(np.asarray(env.backend.raw().actuator_force)[:, cpu.layout.actuator_ids])
        assert (torque[1] <= 0.5 * limit + 1e-3).all() and (torque[2] <= 1e-5).all()
        q = np.asarray(env.backend.raw().qpos)[:, dofs]
        sag = np.abs(q - cpu.layout.qpos0[dofs]).mean(1)
        assert sag[2] > 3 * sag[0], sag

    # a per-simulation reset: only simulation 1 restarts, on both alike
    cpu._reset_physics(np.array([1]))
    gpu._reset_physics(np.array([1]))
    a, b = _frame_arrays(cpu), _frame_arrays(gpu)
    np.testing.assert_allclose(b["qpos"][1], a["qpos"][1], atol=1e-6)
    np.testing.assert_allclose(b["qvel"][1], 0.0)
    assert np.abs(b["qpos"][0] - b["qpos"][1]).max() > 1e-3  # the others went on
    np.testing.assert_allclose(np.asarray(gpu.backend.raw().time)[[0, 2, 3]], 1.0, atol=1e-5)
    assert float(np.asarray(gpu.backend.raw().time)[1]) == 0.0


# -- on-device training -------------------------------------------------------------

ITERATIONS = 32


def test_training_on_mjx_reduces_the_tracking_error(tmp_path):
    """The reaching task, 32 iterations of 64 characters × 16 steps (32,768 decisions),
    the rollout and update jitted on the device. The run directory is an ordinary one:
    its policy, evaluated deterministically on the CPU backend, tracks better than
    the untrained one. (The CPU test trains 150k decisions to halve the error; MJX on
    the CPU is about 4x slower per decision, so this asks for less.)"""
    from anima import policy

    spec = spec_lib.from_dict(_reach_small())
    run = tmp_path / "run"
    steps = ITERATIONS * 64 * 16
    out = train_as_a_fresh_process(spec, run, steps=steps, backend="mjx",
                                   report_steps=steps // 4, progress=lambda line: None)
    assert out["step"] == steps and not out["stopped"]
    rows = [json.loads(ln) for ln in (run / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and all(r["backend"] == "mjx" for r in rows)
    assert rows[-1]["Env/diverged_resets"] == 0

    def mae(pol):
        result = episodes.run(Env(spec, 32, seed=123), pol.act, seconds=4.0)
        return np.mean([t["mae"] for t in result["tracking"].values()])

    untrained = mae(policy.init(spec, out["config"].hidden, seed=0))
    trained = mae(policy.load(run))
    print(f"deterministic tracking error: untrained {untrained:.3f} m, trained {trained:.3f} m; "
          f"reports {[round(r['Tracking/LeftHand'] + r['Tracking/RightHand'], 3) for r in rows]}; "
          f"decisions/s {[round(r['Perf/steps_per_s'] or 0) for r in rows]}")
    assert trained <= 0.9 * untrained, (trained, untrained)  # 0.84 measured at 24 iterations


def test_interrupted_and_resumed_mjx_run_equals_an_uninterrupted_one(tmp_path):
    """The device carry (physics, targets, episode sums) is the checkpoint's environment
    state: stopping after 2 of 4 iterations and resuming gives the same parameters."""
    from anima import policy, train

    spec = spec_lib.from_dict(_reach_small())
    steps = 4 * 64 * 16
    quiet = dict(backend="mjx", report_steps=steps // 4, progress=lambda line: None)
    train_as_a_fresh_process(spec, tmp_path / "a", steps=steps, **quiet)
    out = train_as_a_fresh_process(spec, tmp_path / "b", steps=steps, stop_at=steps // 2, **quiet)
    assert out["stopped"] and out["step"] == steps // 2
    out = train_as_a_fresh_process(spec, tmp_path / "b", steps=steps, resume=True, **quiet)
    assert out["step"] == steps and not out["stopped"]
    for x, y in zip(jax.tree.leaves(policy.load(tmp_path / "a").params),
                    jax.tree.leaves(policy.load(tmp_path / "b").params)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    rows = lambda d: [json.loads(ln) for ln in (d / "metrics.jsonl").read_text().splitlines()]  # noqa: E731
    assert [r["Tracking/LeftHand"] for r in rows(tmp_path / "a")] == \
        [r["Tracking/LeftHand"] for r in rows(tmp_path / "b")]
    # a CPU run is not resumed on MJX
    train.train(spec, tmp_path / "c", steps=64 * 16, stop_at=1, backend="cpu",
                progress=lambda line: None)
    with pytest.raises(Exception, match="CPU backend"):
        train.train(spec, tmp_path / "c", steps=2 * 64 * 16, resume=True, **quiet)
    # nor an MJX run on the CPU
    with pytest.raises(Exception, match="mjx backend"):
        train.train(spec, tmp_path / "b", steps=8 * 64 * 16, resume=True, backend="cpu",
                    progress=lambda line: None)


# -- the seam: external forces and the checkpointable state, on both backends -------

def _body_pos(env, body: int) -> np.ndarray:
    return np.asarray(env.backend.raw().xpos)[:, body].copy()


@pytest.mark.parametrize("backend", ["cpu", "mjx"])
def test_an_external_force_pushes_one_character_until_released_or_reset(backend):
    """A sideways force on character 0's left hand (its arm is free in STAND) for 3
    control steps moves the hand sideways, not character 1's; the backend's state
    round-trips exactly; a reset clears the force. STAND with 4 characters, as the
    parity test above: MJX compiles nothing new."""
    env = Env(spec_lib.from_dict(STAND), 4, backend=backend)
    hand = env.layout.body_ids[env.spec.character_desc.bodies.index("left_hand")]
    hold = np.tile(hold_pose_action(env.static), (4, 1))
    env.reset(seed=5)
    start = _body_pos(env, hand)
    env.backend.apply_force([0], hand, [0.0, 200.0, 0.0])
    for _ in range(3):
        env.step(hold)
    env.backend.apply_force([0], hand, np.zeros(3))
    saved = env.get_state()
    for _ in range(3):
        env.step(hold)
    moved = _body_pos(env, hand) - start
    assert moved[0, 1] > 0.05 and np.abs(moved[1:, 1]).max() < 0.02
    after = _body_pos(env, hand)
    env.set_state(saved)
    for _ in range(3):
        env.step(hold)
    np.testing.assert_allclose(_body_pos(env, hand), after, atol=1e-6)  # exact continuation
    env.reset(seed=5)
    env.step(hold)
    unpushed = _body_pos(env, hand)
    env.backend.apply_force([0], hand, [0.0, 200.0, 0.0])
    env.reset(seed=5)
    env.step(hold)
    np.testing.assert_allclose(_body_pos(env, hand), unpushed, atol=1e-6)  # the reset cleared it
