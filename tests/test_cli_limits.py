"""The command line under bad input (issue 17): sizes beyond anima/limits.py, seeds numpy
refuses, paths the system refuses and specs nested without end are one line on stderr,
exit 2, and nothing is written."""

from __future__ import annotations

from pathlib import Path

import pytest

from anima import cli

SPEC = Path(__file__).resolve().parents[1] / "presets" / "velocity-run.yaml"


def _run(capsys, *argv):
    code = cli.main(list(argv))
    _, err = capsys.readouterr()
    return code, err


@pytest.mark.parametrize("flags, rule", [
    (["--seed", "-1"], "argument --seed: must be in [0, 4,294,967,295] (got -1)"),
    (["--envs", "1000000000"], "argument --envs: must be in [1, 65,536] (got 1,000,000,000)"),
    (["--steps", "0"], "argument --steps: must be in [1, 1,000,000,000,000] (got 0)"),
    (["--envs", "many"], "argument --envs: must be a whole number (got 'many')"),
])
def test_train_flags_out_of_bounds_are_one_line_and_write_nothing(capsys, tmp_path, flags, rule):
    run = tmp_path / "run"
    code, err = _run(capsys, "train", str(SPEC), "--run-dir", str(run), *flags)
    assert code == 2 and err.count("\n") == 1 and rule in err, err
    assert not run.exists()


def test_a_run_dir_the_system_refuses_is_one_line(capsys):
    code, err = _run(capsys, "train", str(SPEC), "--run-dir", "/proc/anima-run", "--steps", "64")
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "/proc/anima-run" in err, err


@pytest.mark.parametrize("text, rule", [
    ("rewards: " + "[" * 3000 + "]" * 3000 + "\n", "nested too deeply"),
    ("rewards: " + "[" * 40 + "]" * 40 + "\n", "nested more than 32 levels deep"),
    ("training: {envs: 100000000}\nrealtime_info: [{label: CoMVelX, min: 0, max: 1}]\n",
     "training.envs: must be in [1, 65,536] (got 100,000,000)"),
    ("scene: {type: stairs, steps: 100000}\nrealtime_info: [{label: CoMVelX, min: 0, max: 1}]\n",
     "must be at most 200"),
    ("physics: {sim_dt: 0.00001, ctrl_dt: 0.025}\nrealtime_info: [{label: CoMVelX, min: 0, max: 1}]\n",
     "physics.sim_dt: must be >= 0.0001"),
    ("training: {hidden: [8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8]}\n"
     "realtime_info: [{label: CoMVelX, min: 0, max: 1}]\n", "must list at most 16 layers"),
])
def test_specs_beyond_the_limits_are_one_line(capsys, tmp_path, text, rule):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    code, err = _run(capsys, "check", str(path))
    assert code == 2 and err.count("\n") == 1 and rule in err, err
