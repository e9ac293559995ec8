"""``anima eval`` and ``anima play``: the eval contract (docs/using.md), --set holds, one-line errors."""

import json
import time

import numpy as np
import pytest

from anima import evaluate
from anima import policy as policy_lib
from anima.cli import main
from anima.env import observation_names

from _runs import make_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("run"))


def one_line_error(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.mark.slow
def test_eval_json_follows_the_contract(run_dir, capsys):
    assert main(["eval", str(run_dir), "--episodes", "3", "--seconds", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(evaluate.CONTRACT_KEYS) <= set(out)
    assert isinstance(out["episodes"], int)
    assert 0.0 < out["mean_episode_seconds"] <= 2.0 + 1e-9
    assert 0.0 <= out["fall_rate"] <= 1.0
    assert set(out["tracking"]) == {"CoMVelX", "LeftHand"}
    assert all(set(v) == {"mae"} and v["mae"] >= 0 for v in out["tracking"].values())
    assert set(out["rewards"]) == {"HeadHeightRelFeet", "CoMVelXError", "LeftHandError"}
    for row in out["rewards"].values():
        assert {"mean", "satisfied"} <= set(row) and 0 <= row["satisfied"] <= 1
    assert out["simulations"] == 3 and out["steps"] == 3 * 80


@pytest.mark.slow
def test_eval_seed_changes_the_draws_and_repeats(run_dir, capsys):
    def run(*extra):
        assert main(["eval", str(run_dir), "--episodes", "3", "--seconds", "2", "--json",
                     *extra]) == 0
        return json.loads(capsys.readouterr().out)

    base, again, other = run(), run("--seed", "0"), run("--seed", "7")
    assert base["seed"] == 0 and other["seed"] == 7
    assert again["tracking"] == base["tracking"] and again["rewards"] == base["rewards"]
    assert other["tracking"] != base["tracking"]  # other initial states and targets


class _ScriptedEnv:
    """Three simulations: the first falls at every 4th step, the second never ends
    (its episodes outlast the evaluation), the third reaches its time limit at step 10."""

    nsim, ctrl_dt, term_names, item_labels, diverged_resets = 3, 0.1, ("Alive",), (), 0
    record_names = ()

    def reset(self):
        self.k = 0
        return np.zeros((3, 1), np.float32)

    def step(self, action):
        self.k += 1
        terminated = np.array([self.k % 4 == 0, False, False])
        truncated = np.array([False, False, self.k == 10])
        info = {"terms": np.ones((3, 1)), "r_norm": np.ones((3, 1)), "errors": np.zeros((3, 0))}
        return np.zeros((3, 1), np.float32), np.ones(3), terminated, truncated, info


def test_an_episode_that_outlasts_the_evaluation_counts_as_one_without_a_fall():
    from anima import episodes

    out = episodes.run(_ScriptedEnv(), lambda obs: obs, seconds=1.0, settle_s=0.0)
    # falls at steps 4 and 8 (the episode begun at step 9 is cut off: left out), one
    # episode of the whole second without a fall, one truncated at its limit
    assert out["episodes"] == 4 and out["fall_rate"] == pytest.approx(0.5)
    assert list(out["per_simulation"]["episodes"]) == [2, 1, 1]
    assert list(out["per_simulation"]["falls"]) == [2, 0, 0]


@pytest.mark.slow
def test_eval_is_deterministic_and_prints_a_table(run_dir, capsys):
    pol = policy_lib.load(run_dir)
    a = evaluate.evaluate(pol, episodes=2, seconds=1.5)
    b = evaluate.evaluate(pol, episodes=2, seconds=1.5)
    for key in evaluate.CONTRACT_KEYS:
        assert a[key] == b[key]
    table = evaluate.format_table(a)
    assert "fall rate" in table and "LeftHand" in table and "CoMVelXError" in table


@pytest.mark.slow
def test_set_holds_the_target_and_tracking_is_measured_against_it(run_dir):
    pol = policy_lib.load(run_dir)
    holds = evaluate.parse_holds(pol.spec, [("CoMVelX", 40.0), ("LeftHand.z", 9.0)],
                                 warn=lambda msg: None)
    assert holds == {"CoMVelX": 40.0, "LeftHand.z": 9.0}
    env = evaluate.make_env(pol, 2, holds)
    obs = env.reset()
    names = observation_names(pol.spec)
    np.testing.assert_array_equal(obs[:, names.index("CoMVelX.target")], 40.0)
    for _ in range(50):  # through falls and restarts: the hold stays
        obs, _, _, _, info = env.step(pol.act(obs))
        np.testing.assert_array_equal(info["targets"][:, env.channel_names.index("CoMVelX")], 40.0)
        np.testing.assert_array_equal(info["targets"][:, env.channel_names.index("LeftHand.z")], 9.0)
        np.testing.assert_array_equal(obs[:, names.index("CoMVelX.target")], 40.0)
    # the untrained walker falls within 1 s: measure from 0.25 s into each episode
    result = evaluate.evaluate(pol, episodes=2, seconds=2.0, holds=holds, settle_s=0.25)
    assert result["tracking_samples"] > 0
    assert 30.0 < result["tracking"]["CoMVelX"]["mae"] < 50.0   # a walker moves at a few m/s
    assert result["tracking"]["LeftHand"]["mae"] > 7.0          # the hand stays below 2 m
    assert result["held"] == holds


def test_set_mistakes_are_one_line_errors(run_dir, capsys):
    one_line_error(capsys, ["eval", str(run_dir), "--set", "CoMVelY=1"],
                   "--set CoMVelY: not a real-time item", "CoMVelX, LeftHand")
    one_line_error(capsys, ["eval", str(run_dir), "--set", "LeftHand=1"],
                   "LeftHand.x=X LeftHand.y=Y LeftHand.z=Z")
    one_line_error(capsys, ["eval", str(run_dir), "--set", "LeftHand.w=1"], "not a real-time item")
    one_line_error(capsys, ["eval", str(run_dir), "--set", "CoMVelX"], "LABEL=VALUE")
    one_line_error(capsys, ["play", str(run_dir), "--headless", "--set", "Nope=2"], "Nope")


def test_a_value_outside_the_trained_range_is_allowed_with_a_warning(run_dir):
    pol = policy_lib.load(run_dir)
    seen = []
    assert evaluate.parse_holds(pol.spec, [("CoMVelX", 3.0)], warn=seen.append) == {"CoMVelX": 3.0}
    assert seen == ["--set CoMVelX=3 is outside the trained range 0..2"]


def test_not_a_run_directory_is_a_one_line_error(tmp_path, capsys):
    for cmd in (["eval"], ["play", "--headless"], ["export", "--onnx", str(tmp_path / "p.onnx")],
                ["render", "--out", str(tmp_path / "v.mp4")]):
        one_line_error(capsys, [cmd[0], str(tmp_path), *cmd[1:]], "not a run directory")


@pytest.mark.slow
def test_play_headless_runs_in_real_time_and_reports_each_second(run_dir, capsys):
    start = time.perf_counter()
    assert main(["play", str(run_dir), "--headless", "--seconds", "2",
                 "--set", "CoMVelX=1.25"]) == 0
    wall = time.perf_counter() - start
    out = capsys.readouterr().out
    reports = [line for line in out.splitlines() if "CoMVelX target" in line]
    assert [line.split()[0] for line in reports] == ["1.00s", "2.00s"]
    assert all("CoMVelX target   1.250 current" in line and "LeftHand target (" in line
               for line in reports)
    assert wall >= 1.9  # paced by the wall clock: 80 steps of 25 ms


def test_play_without_headless_says_where_the_view_is(run_dir, capsys):
    one_line_error(capsys, ["play", str(run_dir)], "studio", "--headless")
