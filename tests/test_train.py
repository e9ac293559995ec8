"""``anima train``: it learns, it resumes exactly, it refuses to mix runs."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pytest

from anima import episodes, policy
from anima import spec as spec_lib
from anima import train
from anima.cli import main
from anima.env import Env, hold_pose_action
from anima.ppo import checkpoint, schedule

from _runs import deterministic, metrics_rows

ROOT = Path(__file__).parent.parent

LOCKED = {b: ["rotation", "translation"] for b in (
    "pelvis", "spine", "chest", "head", "left_thigh", "left_shin", "left_foot",
    "right_thigh", "right_shin", "right_foot")}

# Both hands reach targets drawn in small boxes in front of the body, every other
# body locked: only the arms learn, in a few hundred thousand decisions.
REACH = {
    "character": "walker",
    "realtime_positions": [
        {"label": "LeftHand", "min": [0.1, 0.1, 0.9], "max": [0.5, 0.5, 1.5],
         "generation": "random_at_episode_start",
         "error_reward": {"tol_min": 0.0, "tol_max": 0.6, "priority": 0.5}},
        {"label": "RightHand", "min": [0.1, -0.5, 0.9], "max": [0.5, -0.1, 1.5],
         "generation": "random_at_episode_start",
         "error_reward": {"tol_min": 0.0, "tol_max": 0.6, "priority": 0.5}},
    ],
    "locks": LOCKED,
    "termination": {"head_below": None, "ground_contact": False, "max_seconds": 2.0},
    # a short-horizon task: gamma 0.95, and the fixed step size (kl_target 0) learns it
    # fastest (0.08 m after 150k decisions, against 0.14 m with kl_target 0.01)
    "training": {"preset": "fast", "gamma": 0.95, "kl_target": 0.0},
}

# A tiny learner for the run-directory tests: 8 characters × 8 steps per iteration.
TINY = {**REACH, "training": {"preset": "fast", "envs": 8, "unroll": 8, "batch_size": 32,
                              "hidden": [16, 16], "epochs": 2}}


@pytest.fixture(scope="module", autouse=True)
def compilation_cache(module_compilation_cache):
    """Every train() here builds its env and learner afresh: they share compiled code."""


def _spec(data):
    return spec_lib.from_dict(data)


def _write_spec(tmp_path, data, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(spec_lib.dump(_spec(data)))
    return path


def _params(run_dir):
    return jax.tree.leaves(policy.load(run_dir).params)


# -- it learns ---------------------------------------------------------------------

@pytest.mark.slow
def test_reaching_hands_learn_to_halve_the_tracking_error(tmp_path):
    spec = _spec(REACH)
    out = train.train(spec, tmp_path / "run", steps=150_000, progress=lambda line: None)
    assert out["step"] >= 150_000 and not out["stopped"]

    def mae(pol):
        result = episodes.run(Env(spec, 32, seed=123), pol.act, seconds=4.0)
        return np.mean([t["mae"] for t in result["tracking"].values()])

    untrained = mae(policy.init(spec, out["config"].hidden, seed=0))
    trained = mae(policy.load(tmp_path / "run"))
    assert trained <= 0.5 * untrained, (trained, untrained)
    rows = metrics_rows(tmp_path / "run")
    assert rows[-1]["Tracking/LeftHand"] < rows[0]["Tracking/LeftHand"]


@pytest.mark.slow
def test_run_directory_holds_the_snapshot_checkpoints_events_and_metrics(tmp_path):
    spec = _spec(TINY)
    run = tmp_path / "run"
    train.train(spec, run, steps=192, report_steps=64, checkpoint_steps=64, keep=2,
                progress=lambda line: None)
    assert spec_lib.load(run / "spec.yaml") == spec
    assert spec_lib.dump(spec_lib.load(run / "spec.yaml")) == spec_lib.dump(spec)
    assert checkpoint.list_steps(run / "checkpoints") == [128, 192]  # the last 2 kept
    assert list(run.glob("events.out.tfevents.*"))
    rows = metrics_rows(run)
    assert [r["step"] for r in rows] == [64, 128, 192]
    names = ["Environment/Cumulative Reward", "Environment/Episode Length", "Policy/Entropy",
             "Policy/Learning Rate", "Policy/Value Estimate", "Losses/Policy Loss",
             "Losses/Value Loss", "Losses/approx_kl", "Losses/kl", "Losses/clipfrac",
             "Losses/explained_variance", "Rewards/LeftHandError",
             "Rewards/LeftHandError/satisfied", "Rewards/RightHandError",
             "Tracking/LeftHand", "Tracking/RightHand", "Perf/steps_per_s", "Perf/collect_s",
             "Perf/learn_s", "Env/diverged_resets", "step", "wall_time"]
    for name in names:
        assert name in rows[-1], name
    assert rows[0]["Policy/Learning Rate"] > rows[-1]["Policy/Learning Rate"] > 0
    assert all(r["backend"] == "cpu" for r in rows)
    pol = policy.load(run)  # the eval/export side reads it
    assert pol.step == 192 and pol.hidden == (16, 16)
    _, tree = checkpoint.load_latest(run / "checkpoints")
    assert tree["run"]["backend"] == "cpu"  # the checkpoint names its backend


# -- it resumes exactly --------------------------------------------------------------

@pytest.mark.slow
def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(tmp_path):
    spec = _spec(TINY)
    quiet = dict(report_steps=64, checkpoint_steps=10_000, progress=lambda line: None)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    train.train(spec, whole, steps=256, **quiet)
    first = train.train(spec, cut, steps=256, stop_at=128, **quiet)
    assert first["stopped"] and first["step"] == 128
    assert checkpoint.list_steps(cut / "checkpoints") == [128]
    second = train.train(spec, cut, resume=True, **quiet)
    assert second["step"] == 256 and not second["stopped"]
    for a, b in zip(_params(whole), _params(cut), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    rows_whole, rows_cut = metrics_rows(whole), metrics_rows(cut)
    assert [r["step"] for r in rows_cut] == [64, 128, 192, 256]
    assert [deterministic(r) for r in rows_cut] == [deterministic(r) for r in rows_whole]


@pytest.mark.slow
def test_resume_skips_a_corrupt_checkpoint_naming_it(tmp_path, capsys):
    spec = _spec(TINY)
    run = tmp_path / "run"
    quiet = dict(report_steps=64, checkpoint_steps=64, progress=lambda line: None)
    train.train(spec, run, steps=128, **quiet)
    newest = checkpoint.path_for(run / "checkpoints", 128)
    newest.write_bytes(newest.read_bytes()[:-20])  # truncated
    out = train.train(spec, run, resume=True, steps=192, **quiet)
    assert out["step"] == 192
    assert newest.name in capsys.readouterr().err
    assert [r["step"] for r in metrics_rows(run)] == [64, 128, 192]


@pytest.mark.slow
def test_resume_keeps_the_settings_the_run_was_trained_with(tmp_path, monkeypatch):
    from anima.ppo import learner

    spec = _spec(TINY)
    run = tmp_path / "run"
    train.train(spec, run, steps=64, progress=lambda line: None)
    monkeypatch.setitem(learner.PRESETS["fast"], "gae_lambda", 0.5)  # a newer default
    out = train.train(spec, run, resume=True, steps=128, progress=lambda line: None)
    assert out["step"] == 128 and out["config"].gae_lambda == 0.95


@pytest.mark.slow
def test_a_run_extended_to_more_steps_keeps_its_step_size(tmp_path):
    # 8 characters x 8 steps = 64 steps per iteration, one report row each
    quiet = dict(report_steps=64, checkpoint_steps=64, progress=lambda line: None)
    for kl_target, want in ((0.01, schedule.LR_MIN * 0.5), (0.0, 1e-3 * 0.5)):
        spec = _spec({**TINY, "training": {**TINY["training"], "kl_target": kl_target,
                                            "learning_rate": 1e-3}})
        run = tmp_path / f"kl{kl_target}"
        train.train(spec, run, steps=128, **quiet)
        train.train(spec, run, resume=True, steps=256, **quiet)
        lrs = [r["Policy/Learning Rate"] for r in metrics_rows(run)]
        # the first iteration after the resume starts at step 128 of 256 (decay 0.5). The
        # adaptive run ended with a step size of 0 (its decay reached 0), so it restarts at
        # the schedule's floor instead of its grown factor; the fixed schedule recomputes
        # the decay over the new total (ML-Agents)
        assert lrs[2] == pytest.approx(want, rel=1e-5), (kl_target, lrs)


def test_resumed_step_size_is_continuous_when_a_run_is_extended():
    from anima.ppo.learner import resolve

    cfg = resolve(spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                                 "training: {preset: fast, steps: 10000}\n").training)
    assert schedule.resumed_lr_scale(cfg, 3.0, 4000, 10000) == 3.0  # same steps: exact resume
    scale = schedule.resumed_lr_scale(cfg, 3.0, 4000, 5000)         # extended from 5000 to 10000
    assert scale * (1 - 4000 / 10000) == pytest.approx(3.0 * (1 - 4000 / 5000))
    assert schedule.resumed_lr_scale(cfg, 10.0, 5000, 5000) == pytest.approx(0.01)  # ended: floor
    fixed = dataclasses.replace(cfg, kl_target=0.0)
    assert schedule.resumed_lr_scale(fixed, 1.0, 5000, 5000) == 1.0  # decay recomputed instead


@pytest.mark.slow
def test_sigint_checkpoints_and_exits_cleanly_then_resume_continues(tmp_path):
    spec_file = _write_spec(tmp_path, TINY)
    run = tmp_path / "run"
    script = ("import sys; from anima import spec, train; "
              f"train.train(spec.load({str(spec_file)!r}), {str(run)!r}, steps=64 * 100000, "
              "report_steps=64, checkpoint_steps=10**9)")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "JAX_PLATFORMS": "cpu",
                                 "JAX_COMPILATION_CACHE_DIR": jax.config.jax_compilation_cache_dir,
                                 "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"})
    try:
        deadline = time.monotonic() + 120
        while not (run / "metrics.jsonl").exists() or len(metrics_rows(run)) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err  # the library returns; the CLI maps the signal to 130
    assert "Traceback" not in err
    steps = checkpoint.list_steps(run / "checkpoints")
    assert len(steps) == 1 and steps[0] % 64 == 0 and steps[0] >= 128
    done = steps[0]
    assert main(["train", str(spec_file), "--run-dir", str(run), "--resume",
                 "--steps", str(done + 64)]) == 0
    assert checkpoint.list_steps(run / "checkpoints")[-1] == done + 64
    reported = [r["step"] for r in metrics_rows(run)]
    assert reported == list(range(64, done + 65, 64))  # continued, nothing repeated


# -- it refuses to mix runs (one line, exit 2) -----------------------------------------

def _one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    return err


def test_non_empty_run_dir_without_resume_is_a_usage_error(tmp_path, capsys):
    spec_file = _write_spec(tmp_path, TINY)
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    err = _one_line_error(capsys, ["train", str(spec_file), "--run-dir", str(run)])
    assert "--resume" in err and str(run) in err


@pytest.mark.slow
def test_resume_with_a_different_spec_is_a_usage_error(tmp_path, capsys):
    spec_file = _write_spec(tmp_path, TINY)
    run = tmp_path / "run"
    train.train(_spec(TINY), run, steps=64, progress=lambda line: None)
    other = _write_spec(tmp_path, {**TINY, "termination": {**TINY["termination"], "max_seconds": 3.0}},
                        "other.yaml")
    err = _one_line_error(capsys, ["train", str(other), "--run-dir", str(run), "--resume"])
    assert "termination" in err and "differs" in err
    err = _one_line_error(capsys, ["train", str(spec_file), "--run-dir", str(run), "--resume",
                                   "--envs", "4"])
    assert "--envs" in err


def test_resume_without_a_run_is_a_usage_error(tmp_path, capsys):
    spec_file = _write_spec(tmp_path, TINY)
    err = _one_line_error(capsys, ["train", str(spec_file), "--run-dir", str(tmp_path / "none"),
                                   "--resume"])
    assert "nothing to resume" in err


@pytest.mark.slow
def test_init_mean_pose_starts_the_policy_at_the_initial_pose():
    from anima.ppo import networks
    from anima.ppo.learner import Learner, resolve

    spec = spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                          "training: {preset: fast, init_mean: pose}\n")
    cfg = resolve(spec.training)
    plain = spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n")
    assert cfg.init_mean == "pose" and resolve(plain.training).init_mean == "zero"
    env = Env(spec, 2, seed=0)
    want = hold_pose_action(env.static)
    learner = Learner(cfg, env.obs_dim, env.action_dim)
    state = learner.init(0, mean_action=want)
    mean, _ = learner.policy_apply(state.params, networks.normalize(state.normalizer, env.reset()))
    np.testing.assert_allclose(np.asarray(mean), np.broadcast_to(want, mean.shape), atol=0.05)
    with pytest.raises(spec_lib.SpecError, match="training.init_mean"):
        spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                       "training: {init_mean: crouch}\n")


def test_init_std_sets_the_untrained_policys_spread():
    from anima.ppo import networks
    from anima.ppo.learner import Learner, resolve

    spec = spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                          "training: {preset: fast, init_std: 0.2}\n")
    cfg = resolve(spec.training)
    plain = spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n")
    assert cfg.init_std == 0.2 and resolve(plain.training).init_std == networks.INIT_STD
    learner = Learner(cfg, obs_dim=5, action_dim=3)
    state = learner.init(0)
    obs = np.zeros((4096, 5), np.float32)
    mean, _ = learner.policy_apply(state.params, networks.normalize(state.normalizer, obs))
    action, _ = learner.act(state.params, state.normalizer, obs, state.key, 0)
    spread = np.std(np.asarray(action - mean), axis=0)
    np.testing.assert_allclose(spread, 0.2, rtol=0.05)
    for bad in ("0", "1.5"):
        with pytest.raises(spec_lib.SpecError, match="training.init_std"):
            spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                           f"training: {{init_std: {bad}}}\n")


def test_adaptive_learning_rate_follows_the_kl_target():
    from anima.ppo.learner import resolve

    spec = spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                          "training: {preset: fast, learning_rate: 0.001}\n")
    cfg = resolve(spec.training)
    assert cfg.kl_target == 0.02
    assert schedule.adapt_lr_scale(cfg, 1.0, 0.05) == pytest.approx(1 / 1.5)  # too far: smaller
    assert schedule.adapt_lr_scale(cfg, 1.0, 0.001) == pytest.approx(1.5)     # too timid: larger
    assert schedule.adapt_lr_scale(cfg, 1.0, 0.012) == 1.0                    # on target: kept
    assert schedule.adapt_lr_scale(cfg, 9.0, 0.0) == pytest.approx(10.0)      # lr at most 1e-2
    assert schedule.adapt_lr_scale(cfg, 0.0101, 1.0) == pytest.approx(0.01)   # lr at least 1e-5
    off = resolve(spec_lib.loads("realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
                                 "training: {preset: walker}\n").training)
    assert off.kl_target == 0.0 and schedule.adapt_lr_scale(off, 1.0, 5.0) == 1.0
