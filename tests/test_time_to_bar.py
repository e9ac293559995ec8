"""anima.time_to_bar and its command line, benchmarks/time_to_bar.py: the decisions and
training time to a preset's bar, resumable."""

import json
import time

import jax
import numpy as np
import pytest
import yaml

from anima import policy
from anima import spec as spec_lib
from anima import time_to_bar as core
from anima import train
from anima.errors import UsageError
from anima.ppo import checkpoint

from _runs import deterministic, metrics_rows
from _scripts import load_benchmark
from test_train import TINY

EVAL = dict(episodes=2, seconds=0.2)  # a tiny evaluation: 2 simulations, 0.2 s each


@pytest.fixture(scope="module")
def ttb():
    """The measurement (the package's module)."""
    return core


@pytest.fixture(scope="module")
def script():
    """Its command line (benchmarks/time_to_bar.py)."""
    return load_benchmark("time_to_bar")


@pytest.fixture(scope="module", autouse=True)
def compilation_cache(module_compilation_cache):
    """Every train() here builds its env and learner afresh: they share compiled code."""


def _trial(ttb, tmp_path, **kw):
    """The reaching task of test_train (64 decisions an iteration) as a spec file."""
    path = tmp_path / "reach.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return ttb.Trial("reach", path, **{**dict(seed=0, every=128, max_steps=640), **EVAL, **kw})


def _bar_from(ttb, monkeypatch, step: int | None):
    """A bar met from ``step`` decisions on (never with None), for the reaching task."""
    monkeypatch.setattr(ttb, "problem", lambda name, spec: None)
    monkeypatch.setattr(ttb, "judge", lambda name, r, spec: (
        f"step >= {step}", f"step {r['step']}", step is not None and r["step"] >= step))


def _evaluations(ttb, monkeypatch, sleep=0.0, interrupt_at=None):
    """The real evaluation, slowed by ``sleep`` s; a KeyboardInterrupt (a kill during the
    evaluation) at step ``interrupt_at``, once. Returns the steps it evaluated."""
    real, seen = ttb.evaluate_checkpoint, []

    def evaluate(run_dir, trial, spec):
        step = policy.load(run_dir).step
        seen.append(step)
        if step == interrupt_at and seen.count(step) == 1:
            raise KeyboardInterrupt
        time.sleep(sleep)
        return real(run_dir, trial, spec)

    monkeypatch.setattr(ttb, "evaluate_checkpoint", evaluate)
    return seen


def _log(run):
    return [json.loads(line) for line in (run / "time_to_bar.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_reports_the_first_evaluation_that_met_the_bar_and_excludes_eval_time(
        ttb, tmp_path, monkeypatch):
    _bar_from(ttb, monkeypatch, 256)
    seen = _evaluations(ttb, monkeypatch, sleep=1.5)
    run = tmp_path / "run"
    t0 = time.perf_counter()
    out = ttb.measure(_trial(ttb, tmp_path), run, progress=lambda line: None)
    wall = time.perf_counter() - t0
    assert seen == [128, 256]  # every 128 decisions, stopped at the bar
    assert out["met"] and out["step"] == 256 and out["evaluations"] == 2
    assert checkpoint.list_steps(run / "checkpoints")[-1] == 256  # trained no further
    evals = [r for r in _log(run) if r["event"] == "eval"]
    assert [r["ok"] for r in evals] == [False, True]
    assert out["train_s"] == evals[1]["train_s"] and out["eval_s"] == pytest.approx(
        evals[0]["eval_s"] + evals[1]["eval_s"])
    # the evaluations (each >= 1.5 s) are outside the training clock
    assert all(r["eval_s"] >= 1.5 for r in evals)
    assert out["train_s"] + out["eval_s"] <= wall
    assert out["cores"]["cpu_count"] >= out["cores"]["affinity"] >= 1
    # run again: measured already, nothing trained or evaluated
    assert ttb.measure(_trial(ttb, tmp_path), run, progress=lambda line: None)["step"] == 256
    assert seen == [128, 256]


@pytest.mark.slow
def test_an_interrupted_benchmark_resumes_and_trains_as_an_uninterrupted_run(
        ttb, tmp_path, monkeypatch):
    _bar_from(ttb, monkeypatch, None)  # never met: trains to max_steps
    seen = _evaluations(ttb, monkeypatch, interrupt_at=256)
    trial, run, lines = _trial(ttb, tmp_path, max_steps=384), tmp_path / "run", []
    with pytest.raises(KeyboardInterrupt):  # killed while evaluating step 256
        ttb.measure(trial, run, progress=lines.append)
    assert [r["step"] for r in _log(run) if r["event"] == "eval"] == [128]
    out = ttb.measure(trial, run, progress=lines.append)
    assert seen == [128, 256, 256, 384]  # 128 is not evaluated again
    assert f"resuming {run} at step 256 of 384" in lines  # no decision trained twice
    assert [r["step"] for r in _log(run) if r["event"] == "eval"] == [128, 256, 384]
    assert not out["met"] and out["trained_to"] == 384 and out["step"] is None
    train_s = [r["train_s"] for r in _log(run) if r["event"] == "eval"]
    assert train_s == sorted(train_s)  # the clock continues from the checkpoint's
    # cut at each evaluation and resumed: the same training as one `anima train --steps 384`
    whole = tmp_path / "whole"
    train.train(spec_lib.from_dict(TINY), whole, steps=384, seed=0, progress=lambda line: None)
    assert [deterministic(r) for r in metrics_rows(run)] == \
        [deterministic(r) for r in metrics_rows(whole)]
    for a, b in zip(jax.tree_util.tree_leaves(policy.load(whole).params),
                    jax.tree_util.tree_leaves(policy.load(run).params), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.slow
def test_a_bar_unmet_where_it_gives_up_ends_it_there_and_a_later_one_goes_on(
        ttb, tmp_path, monkeypatch):
    """give_up 256 of max_steps 640: evaluated at 128 and 256, unmet, trained no further,
    on the 640-decision schedule; measured again without giving up, it goes on to 640."""
    _bar_from(ttb, monkeypatch, None)
    seen = _evaluations(ttb, monkeypatch)
    trial, run = _trial(ttb, tmp_path, give_up=256), tmp_path / "run"
    out = ttb.measure(trial, run, progress=lambda line: None)
    assert seen == [128, 256]
    assert not out["met"] and out["trained_to"] == 256 and out["last_step"] == 256
    assert checkpoint.list_steps(run / "checkpoints")[-1] == 256
    assert "not met by 256 decisions" in ttb.report_line(out)
    assert ttb.measure(trial, run, progress=lambda line: None) == out  # finished: nothing more
    assert seen == [128, 256]
    whole = tmp_path / "whole"  # the learning rate decays over 640 decisions, not 256
    train.train(spec_lib.from_dict(TINY), whole, steps=640, seed=0, stop_at=256,
                progress=lambda line: None)
    for a, b in zip(jax.tree_util.tree_leaves(policy.load(whole).params),
                    jax.tree_util.tree_leaves(policy.load(run).params), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    out = ttb.measure(_trial(ttb, tmp_path), run, progress=lambda line: None)
    assert seen == [128, 256, 384, 512, 640]
    assert not out["met"] and out["trained_to"] == 640 and out["give_up"] is None


def test_report_counts_up_to_the_first_met_evaluation_of_the_current_history(ttb, tmp_path):
    def ev(step, ok, train_s):
        return {"event": "eval", "step": step, "train_s": train_s, "eval_s": 10.0, "ok": ok,
                "bar": "b", "measured": f"m{step}"}

    start = {"event": "start", "step": 0, "cores": {"cpu_count": 2, "affinity": 2}}
    records = [start, ev(100, False, 5.0), ev(200, True, 9.0), ev(300, True, 12.0)]
    out = ttb.report(records, _trial(ttb, tmp_path))
    assert (out["step"], out["train_s"], out["eval_s"], out["evaluations"]) == (200, 9.0, 20.0, 2)
    # a resume from step 100 (the newer checkpoint corrupt) trains 200 again: the old 200 is void
    redo = records[:3] + [dict(start, step=100), ev(200, False, 10.0), ev(300, True, 14.0)]
    out = ttb.report(redo, _trial(ttb, tmp_path))
    assert (out["step"], out["train_s"], out["evaluations"]) == (300, 14.0, 3)
    assert "met its bar (b) at 300 decisions, 0.2 min of training (2 cores, 2 usable)" \
        in ttb.report_line(out)


def test_set_overrides_a_learner_setting(ttb, script, tmp_path):
    trial = _trial(ttb, tmp_path, sets={"training.learning_rate": 0.003})
    assert ttb.load_spec(trial).training.learning_rate == 0.003
    assert script.parse_set("training.gamma=0.9") == ("training.gamma", 0.9)


@pytest.mark.parametrize("argv, words", [
    (["no-such-preset"], "unknown preset 'no-such-preset'"),
    (["velocity-run", "--every", "0"], "--every: must be positive (got 0)"),
    (["velocity-run", "--every", "lots"], "--every: must be a whole number (got 'lots')"),
    (["velocity-run", "--set", "training.no_such_field=1"], "no_such_field"),
    (["velocity-run", "--set", "training"], "expected PATH=VALUE"),
    (["velocity-run", "--seconds", "0.5"], "--seconds: must be more than 1 s"),
    (["velocity-run", "--max-steps", "1000", "--give-up", "2000"],
     "--give-up: must be at most --max-steps (1,000); got 2,000"),
])
def test_user_errors_are_one_line_and_exit_2(script, argv, words, capsys, tmp_path):
    assert script.main([*argv, "--run-dir", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and words in err and err.count("\n") == 1
    assert not (tmp_path / "run").exists()  # refused before anything ran


def test_resuming_with_other_settings_is_refused(ttb, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    ttb.append(run / "time_to_bar.jsonl", {"event": "start", "step": 0,
                                           **_trial(ttb, tmp_path).settings()})
    with pytest.raises(UsageError, match="started with every 128, not 256"):
        ttb.measure(_trial(ttb, tmp_path, every=256), run)


def test_a_spec_its_bar_cannot_judge_is_refused_before_it_trains(ttb, tmp_path):
    run = tmp_path / "run"
    with pytest.raises(UsageError, match="^'reach' has no bar in docs/results.md"):
        ttb.measure(_trial(ttb, tmp_path), run)
    assert not run.exists()
