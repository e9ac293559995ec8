"""``anima sweep`` with ``until_bar``: each trial trains until its bar is met
(anima.time_to_bar), the table reads the decisions and minutes to it, a finished
measurement is not run again."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from anima import time_to_bar as ttb
from anima.cli import main
from anima.errors import UsageError
from anima.ppo import checkpoint
from anima.sweep import file as sweep_file
from anima.sweep import runner, trial

from test_sweep import PRESET, _result, _trained
from test_train import LOCKED, TINY



def _write(tmp_path, text: str) -> Path:
    (tmp_path / "run.yaml").write_text(PRESET)
    (tmp_path / "reach.yaml").write_text(yaml.safe_dump(TINY))  # no bar of its name
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    return path


# -- the file: one-line errors naming the field, exit 2 ---------------------------

BAD = [
    ("spec: run.yaml\nuntil_bar: {every: 0}\n",
     "until_bar.every: must be in [1, 1,000,000,000,000] (got 0)"),
    ("spec: run.yaml\nuntil_bar: {evry: 500}\n",
     "until_bar.evry: unknown key (did you mean 'every'?)"),
    ("spec: run.yaml\nuntil_bar: 500\n", "until_bar: must be a mapping (got 500)"),
    ("spec: run.yaml\nuntil_bar: {every: 500, seconds: 1}\n",
     "until_bar.seconds: must be more than 1 s (tracking errors count after the first 1 s of "
     "an episode; got 1)"),
    ("spec: run.yaml\nuntil_bar: {every: 500, episodes: 0}\n",
     "until_bar.episodes: must be in [1, 65,536] (got 0)"),
    ("spec: reach.yaml\nuntil_bar: {every: 500}\n",
     "until_bar: the base spec's name 'reach' has no bar in docs/results.md (bars: any spec "
     "whose evaluation sweeps CoMVelX; squat, hands, stairs, doors, quadruped-trot, "
     "quadruped-bound; path..., biped..., kangaroo...); name a bar with until_bar.bar "
     "(trial reach)"),
    ("spec: reach.yaml\nuntil_bar: {every: 500, bar: gallop}\n",
     "until_bar.bar: 'gallop' has no bar to meet: docs/results.md judges it by eye "
     "(trial reach)"),
    ("spec: run.yaml\nuntil_bar: {every: 500, give_up: 4096}\n",
     "until_bar.give_up: must be at most steps (2,048): the trials train no further "
     "(got 4,096)"),
    ("spec: reach.yaml\nuntil_bar: {every: 500, bar: squat}\n",
     "until_bar.bar: 'squat' judges a sweep of a steered scalar: the spec has none with a "
     "fixed range (trial reach)"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_a_broken_until_bar_is_one_line_naming_the_field(tmp_path, capsys, text, message):
    path = _write(tmp_path, text + "steps: 2048\n")
    assert main(["sweep", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {path}: {message}\n"


def test_a_trial_that_gave_up_is_trained_until_a_sweep_gives_up_later(tmp_path):
    """Its log holds evaluations at 512 and 1,024, neither met: trained for a sweep that
    gives up at 1,024, not for one that goes on to its steps (2,048)."""
    runs, recs = tmp_path / "runs", {}
    for give_up in ("give_up: 1024", "episodes: 16"):
        path = _write(tmp_path, "spec: run.yaml\nsteps: 2048\n"
                                f"until_bar: {{every: 512, {give_up}}}\n")
        (recs[give_up],) = runner.prepare(sweep_file.load(path), tmp_path / give_up, runs)
    rec = recs["give_up: 1024"]
    Path(rec.run_dir).mkdir(parents=True)
    log = Path(rec.run_dir) / ttb.LOG
    ttb.append(log, {"event": "start", "step": 0, "cores": ttb.cores(),
                     **trial.measurement(rec).settings()})
    for step in (512, 1024):
        ttb.append(log, {"event": "eval", "step": step, "train_s": step / 100, "eval_s": 1.0,
                         "ok": False, "bar": "b", "measured": "m"})
    assert trial.trained(rec)
    assert not trial.trained(recs["episodes: 16"])


def test_each_trial_measures_its_base_specs_bar(tmp_path, capsys):
    path = _write(tmp_path, "specs: [run.yaml, reach.yaml]\nsteps: 2048\nseeds: 2\n"
                            "until_bar: {every: 512, bar: hands, episodes: 4, seconds: 2}\n")
    plan = sweep_file.load(path)
    recs = runner.prepare(plan, tmp_path / "s")
    assert recs[0].until_bar == {"bar": "hands", "every": 512, "episodes": 4, "seconds": 2.0,
                                 "bar_spec": str((tmp_path / "s/specs/bars/run.yaml").resolve()),
                                 "give_up": None}
    assert [Path(r.until_bar["bar_spec"]).name for r in recs] == \
        ["run.yaml", "run.yaml", "reach.yaml", "reach.yaml"]
    bar_spec = ttb.load_bar_spec(trial.measurement(recs[2]))
    assert bar_spec.realtime_positions == plan.variants[1].base_spec.realtime_positions
    assert trial.measurement(recs[1]).settings() == {
        "preset": "hands", "seed": 1, "every": 512, "max_steps": 2048, "set": {},
        "episodes": 4, "seconds": 2.0}
    assert main(["sweep", str(path), "--dry-run", "--storage", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "  run-s1: run, seed 1: new\n" in out
    assert "  until the bar of hands: an evaluation every 512 decisions (4 x 2 s)\n" in out


# -- run directories of the other kind, or of other settings, are refused ------------

def test_a_run_of_another_kind_or_other_settings_is_refused(tmp_path):
    measured = _write(tmp_path, "spec: run.yaml\nsteps: 1000\nuntil_bar: {every: 500}\n")
    plan = sweep_file.load(measured)
    _trained(tmp_path / "a" / "run-s0", tmp_path / "run.yaml", 1000)
    with pytest.raises(UsageError, match=r"^trial run-s0: .*run-s0 was trained without "
                                         r"measuring its time to the bar \(no time_to_bar.jsonl\)"):
        runner.prepare(plan, tmp_path / "s", tmp_path / "a")
    (tmp_path / "b" / "run-s0").mkdir(parents=True)
    other = trial.measurement(runner.records(plan, tmp_path / "s", tmp_path / "b")[0])
    ttb.append(tmp_path / "b" / "run-s0" / ttb.LOG, {
        "event": "start", "step": 0, **{**other.settings(), "every": 250}})
    with pytest.raises(UsageError, match="^trial run-s0: .*: this run was started with every "
                                         "250, not 500: resume it with the same settings"):
        runner.prepare(plan, tmp_path / "s", tmp_path / "b")
    plain = sweep_file.load(_write(tmp_path, "spec: run.yaml\nsteps: 1000\n"))
    with pytest.raises(UsageError, match=r"^trial run-s0: .*run-s0 holds a measurement of its "
                                         r"time to the bar \(time_to_bar.jsonl\): add the "
                                         r"sweep's until_bar, or use another --runs"):
        runner.prepare(plain, tmp_path / "s", tmp_path / "b")


# -- the table ----------------------------------------------------------------------

def _bar(met: bool, step: int, minutes: float):
    return {"met": met, "step": step if met else None, "train_s": 60 * minutes,
            "trained_to": step, "bar": "B", "measured": "m", "evaluations": 2, "eval_s": 10.0}


def test_the_table_has_each_trials_time_to_the_bar_and_its_mean_over_those_that_met_it(
        tmp_path):
    path = _write(tmp_path, "spec: run.yaml\nsteps: 4000\nseeds: 3\n"
                            "until_bar: {every: 1000}\n"
                            "variants:\n  - {name: slow, training.learning_rate: 0.0001}\n"
                            "  - {name: quick, training.learning_rate: 0.001}\n")
    plan = sweep_file.load(path)
    times = {"run--slow-s0": _bar(True, 1000, 1.0), "run--slow-s1": _bar(False, 4000, 4.5),
             "run--slow-s2": _bar(True, 3000, 2.0), "run--quick-s0": _bar(False, 4000, 4.0),
             "run--quick-s1": _bar(False, 4000, 4.2)}  # quick-s2 did not finish
    results = {name: {"name": name, "evals": {"eval": _result(0.0, 0.5)}, "time_to_bar": t}
               for name, t in times.items()}
    tab = runner.table(plan, results, ["run--quick-s2"])
    assert tab["until_bar"] == {"every": 1000, "bar": None, "episodes": 16, "seconds": 10.0,
                                "give_up": None}
    slow = tab["variants"]["run--slow"]["time_to_bar"]
    assert (slow["bar"], slow["met"], slow["finished"]) == ("B", 2, 3)
    assert slow["step"] == {"mean": 2000.0, "std": 1000.0, "runs": [1000, None, 3000]}
    assert slow["train_min"] == {"mean": 1.5, "std": 0.5, "runs": [1.0, None, 2.0]}
    assert slow["runs"][1] == {"met": False, "step": None, "train_s": 270.0, "trained_to": 4000}
    quick = tab["variants"]["run--quick"]["time_to_bar"]
    assert (quick["met"], quick["finished"], quick["runs"][2]) == (0, 2, None)
    assert "step" not in quick and "train_min" not in quick
    text = runner.write_table(tmp_path, tab)
    assert json.loads((tmp_path / "table.json").read_text()) == tab
    assert (tmp_path / "table.md").read_text() == text
    assert "| time to the bar (B): met by 2 of 3 | mean ± std over those that met it " \
           "(each seed's) |\n| --- | ---: |\n" \
           "| decisions to the bar | 2,000 ± 1,000 (1,000, not met by 4,000, 3,000) |\n" \
           "| training minutes to the bar | 1.5 ± 0.5 (1.0, not met in 4.5, 2.0) |\n" in text
    assert "### time to the bar: head to head\n\n" \
           "| 4,000 decisions at most, an evaluation every 1,000 | run--slow | run--quick |\n" \
           "| --- | ---: | ---: |\n" \
           "| met the bar (seeds) | 2 of 3 | 0 of 3 |\n" \
           "| decisions to the bar | 2,000 ± 1,000 (1,000, not met by 4,000, 3,000) | " \
           "– (not met by 4,000, not met by 4,000, –) |\n" \
           "| training minutes to the bar | 1.5 ± 0.5 (1.0, not met in 4.5, 2.0) | " \
           "– (not met in 4.0, not met in 4.2, –) |\n" in text


# -- a real sweep ---------------------------------------------------------------------

# The pelvis held in place (every body locked) and a target on the ground at its feet
# (near) or 3 m away (far): the path bar, the pelvis within 0.5 m of the target, is met
# at the first evaluation or never.
STILL = {**TINY, "locks": LOCKED, "realtime_positions": [
    {"label": "Pelvis", "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 0.0],
     "generation": "random_at_episode_start", "horizontal_only": True,
     "error_reward": {"tol_min": 0.0, "tol_max": 1.0, "priority": 0.5}}]}
STILL_SWEEP = """spec: path-still.yaml
steps: 256
until_bar: {every: 128, episodes: 2, seconds: 1.5}
evals:
  - {episodes: 2, seconds: 1.5}
variants:
  - name: near
    realtime_positions[0].max: [0.0, 0.0, 0.0]
  - name: far
    realtime_positions[0].min: [3.0, 0.0, 0.0]
    realtime_positions[0].max: [3.0, 0.0, 0.0]
checkpoint_steps: 128
report_steps: 64
"""


@pytest.mark.slow
def test_a_sweep_until_the_bar_stops_each_trial_at_its_bar_and_is_not_run_again(
        tmp_path, capsys):
    (tmp_path / "path-still.yaml").write_text(yaml.safe_dump(STILL))
    path = tmp_path / "sweep.yaml"
    path.write_text(STILL_SWEEP)
    storage = tmp_path / "s"
    env = {**os.environ, runner.LOCAL_ONLY: "0", "JAX_PLATFORMS": "cpu"}
    first = subprocess.run([sys.executable, "-m", "anima.cli", "sweep", str(path), "--storage",
                            str(storage), "--trials-at-once", "2"],
                           capture_output=True, text=True, timeout=1200, env=env)
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    assert "path-still--near-s0: done (met its bar at 128 decisions" in first.stdout
    assert "path-still--far-s0: done (bar not met by 256 decisions" in first.stdout

    near, far = (storage / "trials" / f"path-still--{v}-s0" for v in ("near", "far"))
    assert trial.done_steps(near) == trial.done_steps(far) == 256  # both measured within 256
    assert checkpoint.list_steps(near / "checkpoints")[-1] == 128  # stopped at its bar
    assert checkpoint.list_steps(far / "checkpoints")[-1] == 256
    for run, steps, oks in ((near, [128], [True]), (far, [128, 256], [False, False])):
        evals = [r for r in ttb.read_log(run / ttb.LOG) if r["event"] == "eval"]
        assert [r["step"] for r in evals] == steps and [r["ok"] for r in evals] == oks
    tab = json.loads((storage / "table.json").read_text())
    met, missed = (tab["variants"][v]["time_to_bar"] for v in ("path-still--near",
                                                                "path-still--far"))
    assert met["bar"] == missed["bar"] == "pelvis within 0.5 m of the moving target"
    assert (met["met"], met["step"]["runs"], met["runs"][0]["trained_to"]) == (1, [128], 128)
    assert (missed["met"], missed["runs"][0]["trained_to"]) == (0, 256)
    text = (storage / "table.md").read_text()
    assert "| decisions to the bar | 128 ± 0 (128) | – (not met by 256) |" in text
    # the sweep's evaluation read each trial's final checkpoint
    near_eval = tab["variants"]["path-still--near"]["evals"]["2x1.5s"]
    assert near_eval["mae/Pelvis"]["mean"] < 0.01
    assert tab["variants"]["path-still--far"]["evals"]["2x1.5s"]["mae/Pelvis"]["mean"] > 2.9

    assert main(["sweep", str(path), "--storage", str(storage)]) == 0  # again: nothing to do
    out = capsys.readouterr().out
    assert "2 of 2 trials already finished" in out and "Ray" not in out
    assert json.loads((storage / "table.json").read_text()) == tab
