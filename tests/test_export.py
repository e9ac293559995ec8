"""``anima export``: the ONNX model matches the JAX policy; the sidecar names every slot."""

import json

import numpy as np
import pytest

from anima import env as env_lib
from anima import policy as policy_lib
from anima.cli import main

from _runs import ITEMS, SYMMETRIC, make_run

ort = pytest.importorskip("onnxruntime")
TOL = 1e-5


@pytest.fixture(scope="module", params=["symmetric", "no-symmetry"])
def exported(request, tmp_path_factory):
    base = tmp_path_factory.mktemp(request.param)
    text = SYMMETRIC if request.param == "symmetric" else ITEMS
    run = make_run(base / "run", text, hidden=(64, 48), seed=3, scramble=True)
    assert main(["export", str(run), "--onnx", str(base / "policy.onnx")]) == 0
    session = ort.InferenceSession(str(base / "policy.onnx"), providers=["CPUExecutionProvider"])
    return policy_lib.load(run), session, base


def reference(pol, env, obs):
    """JAX: the policy's action, expanded and mapped to PD targets and strengths."""
    full, targets, strengths = env_lib.controls(env.static, pol.act(obs))
    return {"actions": full, "targets": targets, "strengths": strengths}


def check(session, pol, env, obs):
    names = [o.name for o in session.get_outputs()]
    got = dict(zip(names, session.run(None, {"obs": obs.astype(np.float32)})))
    want = reference(pol, env, obs)
    for key in ("actions", "targets", "strengths"):
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=TOL, err_msg=key)
    return got


def test_onnx_matches_jax_on_random_observations(exported):
    pol, session, _ = exported
    env = env_lib.Env(pol.spec, nsim=1)
    obs = np.random.default_rng(0).normal(0, 2, (256, pol.obs_dim)).astype(np.float32)
    got = check(session, pol, env, obs)
    assert got["targets"].shape == (256, 26) and got["strengths"].shape == (256, 13)
    assert got["actions"].shape == (256, 39)
    a = got["actions"]
    assert (np.abs(a) == 1).mean() > 0.05 and (np.abs(a) < 0.9).mean() > 0.2  # both regimes
    assert (got["strengths"] >= 0).all() and (got["strengths"] <= 1).all()


@pytest.mark.slow
def test_onnx_matches_jax_on_environment_observations(exported):
    pol, session, _ = exported
    env = env_lib.Env(pol.spec, nsim=8, seed=1)
    obs = env.reset()
    seen = [obs]
    for _ in range(20):
        obs, *_ = env.step(pol.act(obs))
        seen.append(obs)
    check(session, pol, env, np.concatenate(seen))


def test_symmetry_is_expanded_in_the_model(exported):
    pol, session, _ = exported
    obs = np.random.default_rng(1).normal(size=(16, pol.obs_dim)).astype(np.float32)
    names = [o.name for o in session.get_outputs()]
    got = dict(zip(names, session.run(None, {"obs": obs})))
    full = list(pol.actions.full_names)
    left, right = got["actions"][:, full.index("left_upper_arm_flex")], \
        got["actions"][:, full.index("right_upper_arm_flex")]
    strength_l = got["strengths"][:, full.index("left_thigh_strength") - 26]
    strength_r = got["strengths"][:, full.index("right_thigh_strength") - 26]
    if pol.action_dim < 39:
        assert np.abs(np.abs(left) - np.abs(right)).max() < TOL
        np.testing.assert_array_equal(strength_l, strength_r)
    else:
        assert np.abs(np.abs(left) - np.abs(right)).max() > 1e-3


def test_sidecar_names_every_slot(exported):
    pol, session, base = exported
    side = json.loads((base / "policy.onnx.json").read_text())
    assert side["format"] == "anima-policy-onnx" and side["onnx"] == "policy.onnx"
    assert side["obs_dim"] == pol.obs_dim == len(side["inputs"]["obs"]["names"])
    assert side["inputs"]["obs"]["names"] == env_lib.observation_names(pol.spec)
    assert side["inputs"]["obs"]["names"][-6:] == [
        "LeftHand.target.x", "LeftHand.target.y", "LeftHand.target.z",
        "LeftHand.current.x", "LeftHand.current.y", "LeftHand.current.z"]
    out = side["outputs"]
    assert out["targets"]["names"] == list(pol.spec.character_desc.dof_names)
    assert len(out["targets"]["lo"]) == len(out["targets"]["hi"]) == 26
    assert out["strengths"]["names"][0] == "spine_strength" and len(out["strengths"]["names"]) == 13
    assert out["actions"]["names"] == out["targets"]["names"] + out["strengths"]["names"]
    assert side["ctrl_dt"] == pol.spec.physics.ctrl_dt and side["step"] == 4096
    assert side["spec"].endswith("run/spec.yaml") and side["action_dim"] == pol.action_dim
    assert [i.name for i in session.get_inputs()] == ["obs"]
    for o in session.get_outputs():
        assert o.shape == out[o.name]["shape"]
    assert session.get_inputs()[0].shape == ["N", pol.obs_dim]


def test_export_mistakes_are_one_line_errors(exported, tmp_path, capsys):
    _, _, base = exported
    assert main(["export", str(base / "run"), "--onnx", str(tmp_path / "nowhere" / "p.onnx")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err
