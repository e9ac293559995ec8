"""Run directories, checkpoints and trained-policy loading."""

import numpy as np
import pytest

from anima import policy as policy_lib
from anima import spec as spec_lib
from anima.ppo import checkpoint

SPEC = """
realtime_info: [{label: CoMVelX, min: 0, max: 2}]
rewards: [{label: HeadHeightRelFeet, objective: maximize, tol_min: 0, tol_max: 1.5, priority: 0.5}]
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
"""


def test_save_and_load_round_trip(tmp_path):
    pol = policy_lib.init(spec_lib.loads(SPEC), hidden=(32, 16), seed=1)
    pol.step = 1234
    policy_lib.save(tmp_path, pol)
    back = policy_lib.load(tmp_path)
    assert back.step == 1234 and back.hidden == (32, 16) and back.action_dim == 25
    obs = np.random.default_rng(0).normal(size=(5, pol.obs_dim)).astype(np.float32)
    np.testing.assert_array_equal(back.act(obs), pol.act(obs))
    assert (np.abs(back.act(obs)) <= 1).all()


def test_corrupt_newest_checkpoint_is_skipped_with_its_name(tmp_path):
    pol = policy_lib.init(spec_lib.loads(SPEC), hidden=(8,))
    for step in (10, 20):
        pol.step = step
        policy_lib.save(tmp_path, pol)
    newest = checkpoint.path_for(tmp_path / "checkpoints", 20)
    newest.write_bytes(newest.read_bytes()[:-7])  # truncated
    messages = []
    step, _ = checkpoint.load_latest(tmp_path / "checkpoints", warn=messages.append)
    assert step == 10
    assert messages == [f"skipping checkpoint {newest}: checksum mismatch (truncated or corrupted)"]


def test_only_the_last_k_are_kept_and_writes_are_atomic(tmp_path):
    for step in range(1, 6):
        checkpoint.save(tmp_path, step, {"x": np.arange(3) * step}, keep=2)
    assert checkpoint.list_steps(tmp_path) == [4, 5]
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]
    np.testing.assert_array_equal(checkpoint.read(checkpoint.path_for(tmp_path, 5))["x"],
                                  [0, 5, 10])


def test_not_a_run_directory_is_a_one_line_error(tmp_path):
    with pytest.raises(policy_lib.RunError, match="not a run directory"):
        policy_lib.load(tmp_path)
    (tmp_path / "spec.yaml").write_text(SPEC)
    with pytest.raises(policy_lib.RunError, match="no valid checkpoint"):
        policy_lib.load(tmp_path)
