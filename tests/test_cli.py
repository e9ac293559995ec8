"""The command line: outputs other tools read, and one-line errors with exit 2."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from anima.cli import main

ROOT = Path(__file__).parent.parent


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "anima.cli", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env={**os.environ, "JAX_PLATFORMS": "cpu"})


def test_labels_json_lists_the_registry(capsys):
    assert main(["labels", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_name = {r["name"]: r for r in rows}
    for name in ("CoMVelX", "HeadHeightRelFeet", "AngVelSumMag", "JointPower", "ActionRate"):
        assert by_name[name]["kind"] == "scalar"
    for name in ("CoM", "Pelvis", "Head", "LeftHand", "RightHand", "LeftFoot", "RightFoot"):
        assert by_name[name]["kind"] == "position"
    assert by_name["CoMVelX"]["unit"] == "m/s" and by_name["CoMVelX"]["description"]
    assert set(rows[0]) == {"name", "kind", "unit", "description", "roles"}
    assert by_name["HeadHeightRelFeet"]["roles"] == ["head", "left_foot", "right_foot"]
    assert by_name["CoMVelX"]["roles"] == []


def test_check_json_follows_the_contract(capsys):
    assert main(["check", str(ROOT / "presets/velocity-run-antisymmetric.yaml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["full_action_dim"] == 39 and out["action_dim"] == 25
    assert out["obs_dim"] == 16 * 16 + 3 + 2
    terms = {r["label"]: r for r in out["rewards"]}
    assert terms["CoMVelX"] == {"name": "CoMVelXError", "label": "CoMVelX",
                                "objective": "minimize", "tol_min": 0.04, "tol_max": 2.0,
                                "priority": 0.4, "auto": True}
    assert terms["HeadHeightRelFeet"]["auto"] is False
    assert out["symmetry"] == {p: "A" for p in ("thighs", "shins", "feet", "arms", "forearms")}
    assert out["realtime_info"][0]["label"] == "CoMVelX"
    assert out["locks"] == {} and out["warnings"] == []
    assert {"obs_dim", "action_dim", "full_action_dim", "rewards", "realtime_info",
            "realtime_positions", "symmetry", "locks", "warnings"} <= set(out)


@pytest.mark.slow
def test_check_prints_a_summary_and_warnings(tmp_path):
    spec = tmp_path / "conflict.yaml"
    spec.write_text("realtime_info: [{label: CoMVelX, min: 0, max: 3}]\n"
                    "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 5,"
                    " priority: 0.4}]\n")
    res = run("check", str(spec))
    assert res.returncode == 0
    assert "warning: rewards[0] (CoMVelX) acts on the label of realtime_info[0]" in res.stderr
    assert "CoMVelXError" in res.stdout and "(auto)" in res.stdout


@pytest.mark.parametrize("text,message", [
    ("rewards:\n  - {label: CoMVelX, objective: maximize, tol_min: 0, tol_max: 1, priority: 0.5}\n"
     "  - {label: CoMHeight, objective: maximize, tol_min: 2.0, tol_max: 0.5, priority: 0.1}\n",
     "rewards[1].tol_max: must be greater than tol_min (got 0.5 <= 2.0)"),
    ("rewardz: []\n", "rewardz: unknown key (did you mean 'rewards'?)"),
    ("rewards: []\n", "rewards: nothing to learn: add a reward or a real-time item"),
])
@pytest.mark.slow
def test_a_bad_spec_is_one_line_and_exit_2(tmp_path, text, message):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    res = run("check", str(spec))
    assert res.returncode == 2
    assert res.stdout == ""
    assert res.stderr == f"error: {spec}: {message}\n"


@pytest.mark.slow
def test_usage_mistakes_are_one_line_and_exit_2():
    for args in (["frobnicate"], ["check"], ["bench", "--nsim", "0"], ["check", "nope.yaml"]):
        res = run(*args)
        assert res.returncode == 2, args
        assert res.stderr.count("\n") == 1 and res.stderr.startswith("error: "), res.stderr
        assert "Traceback" not in res.stderr
