"""``anima export --web``: the step graph computes what the environment computes, the
written scene is the built model, the page's loop is the backend's, and the folder, the
command and the studio's zip."""

import json
import shutil
import zipfile
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from anima import env as env_lib
from anima import policy as policy_lib
from anima import web_export
from anima.cli import main
from anima.evaluate import unlocked
from anima.physics.cpu import CpuBackend
from anima.physics.model import build

from _runs import SYMMETRIC, make_run
from _web_reference import reference

ort = pytest.importorskip("onnxruntime")
PRESETS = Path(__file__).parent.parent / "presets"
# float32 graph against float32 JAX: the same operations, summed in other orders
# (force_limit in fractions of each actuator's torque limit)
TOL = {"obs": 1e-4, "actions": 1e-4, "ctrl": 1e-4, "force_limit": 1e-4, "values": 1e-4,
       "fallen": 0.0}


@pytest.fixture
def page(tmp_path, monkeypatch):
    """A stand-in for the built page (anima/studio/static_export)."""
    folder = tmp_path / "page"
    (folder / "assets").mkdir(parents=True)
    (folder / "index.html").write_text("<!doctype html><title>page</title>\n")
    (folder / "assets" / "main.js").write_text("// the page\n")
    monkeypatch.setattr(web_export, "PAGE", folder)
    return folder


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """An untrained run with a scalar and a position channel and symmetry."""
    return make_run(tmp_path_factory.mktemp("small") / "run", SYMMETRIC, hidden=(32, 32),
                    seed=3, scramble=True)


def _session(model):
    return ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])


def _run_graph(session, raw, target) -> dict:
    feed = {n: np.asarray(getattr(raw, n), np.float32) for n in web_export.RAW_INPUTS}
    feed["target"] = np.asarray(target, np.float32)
    return dict(zip(web_export.OUTPUTS, session.run(list(web_export.OUTPUTS), feed)))


def _environment(pol, st, raw, target) -> dict:
    """What training computes at (raw, target): the outputs' JAX counterparts."""
    lay = st.layout
    state = env_lib.initial_state(st, jax.random.PRNGKey(0), raw.qpos.shape[0])
    state = state._replace(target=jnp.asarray(target))
    obs = np.asarray(env_lib.observe(st, state, raw))
    full, pd_target, strength = env_lib.controls(st, pol.act(obs))
    _, out = env_lib.measure(st, state, raw, full)
    n = obs.shape[0]
    ctrl, limit = np.zeros((n, lay.nu)), np.zeros((n, lay.nu))
    ctrl[:, lay.actuator_ids] = pd_target
    limit[:, lay.actuator_ids] = (np.clip(strength, 0, 1)[:, lay.dof_joint]
                                  * lay.torque_limit[lay.dof_joint])
    return {"obs": obs, "actions": full, "ctrl": ctrl, "force_limit": limit,
            "values": np.asarray(out.values), "fallen": np.asarray(out.terminated, np.float32)}


def _visited_states(env, rng, steps=48, every=4):
    """(raw, targets) seen under random actions and random targets, before any reset (so
    that falls are among them)."""
    st = env.static
    env.reset()
    tab = st.targets
    seen = []
    for k in range(steps):
        action = rng.uniform(-1, 1, (env.nsim, env.action_dim)).astype(np.float32)
        _, pd_target, strength = env_lib.controls(st, action)
        env.backend.step(pd_target, strength)
        if k % every == every - 1:
            target = tab.lo + rng.uniform(0, 1, (env.nsim, tab.size)) * (tab.hi - tab.lo)
            seen.append((env.backend.raw(copy=True), target.astype(np.float32)))
    return seen


def _compare(pol, seed=1) -> dict:
    """Max |graph - environment| per output over visited states."""
    env = env_lib.Env(unlocked(pol.spec), nsim=16, seed=seed)
    session = _session(web_export.step_graph(pol, env.static))
    lay = env.layout
    scale = {k: 1.0 for k in TOL}
    scale["force_limit"] = np.ones(lay.nu)
    scale["force_limit"][lay.actuator_ids] = lay.torque_limit[lay.dof_joint]
    worst, fallen = {k: 0.0 for k in TOL}, []
    for raw, target in _visited_states(env, np.random.default_rng(seed)):
        got, want = _run_graph(session, raw, target), _environment(pol, env.static, raw, target)
        for k in TOL:
            assert got[k].shape == want[k].shape, k
            worst[k] = max(worst[k], float((np.abs(got[k] - want[k]) / scale[k]).max()))
        fallen.append(want["fallen"])
    return {"worst": worst, "fell": float(np.mean(fallen))}


def _assert_close(result):
    print("graph - environment, max |diff|:", result)
    for k, tol in TOL.items():
        assert result["worst"][k] <= tol, (k, result["worst"][k])


# -- the step graph ---------------------------------------------------------------

def test_graph_contract(small_run):
    pol = policy_lib.load(small_run)
    st = env_lib.tables(pol.spec).static
    session = _session(web_export.step_graph(pol, st))
    lay = st.layout
    inputs = {i.name: i.shape for i in session.get_inputs()}
    assert inputs == {"qpos": ["N", lay.nq], "qvel": ["N", lay.nv], "xpos": ["N", lay.nbody, 3],
                      "xquat": ["N", lay.nbody, 4], "xipos": ["N", lay.nbody, 3],
                      "cvel": ["N", lay.nbody, 6], "subtree_com": ["N", lay.nbody, 3],
                      "sensordata": ["N", lay.nsensordata], "actuator_force": ["N", lay.nu],
                      "target": ["N", 4]}
    outputs = {o.name: o.shape for o in session.get_outputs()}
    assert outputs == {"obs": ["N", pol.obs_dim], "actions": ["N", 39], "ctrl": ["N", lay.nu],
                       "force_limit": ["N", lay.nu], "values": ["N", 4], "fallen": ["N"]}
    assert all(i.type == "tensor(float)" for i in session.get_inputs() + session.get_outputs())


def test_graph_matches_the_environment_with_positions_and_symmetry(small_run):
    result = _compare(policy_lib.load(small_run))
    _assert_close(result)
    assert 0 < result["fell"] < 1  # states that fell and states that did not


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["velocity-run", "squat", "hands"])
def test_graph_matches_the_environment_for_presets(preset):
    _assert_close(_compare(policy_lib.load(PRESETS / preset)))


def test_a_label_reading_the_action_is_refused(tmp_path):
    run = make_run(tmp_path / "run", "realtime_info: [{label: ActionRate, min: 0, max: 1}]\n")
    pol = policy_lib.load(run)
    with pytest.raises(web_export.UsageError, match="realtime_info: ActionRate reads the last action"):
        web_export.step_graph(pol, env_lib.tables(pol.spec).static)


# -- the scene and the page's loop ---------------------------------------------------

def _written(spec, folder):
    folder.mkdir()
    patches = web_export.write_scene(spec, folder)
    m = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    return m, patches


@pytest.mark.parametrize("preset", ["velocity-run", "squat"])  # squat: connect locks
def test_scene_reloads_to_the_built_model(preset, tmp_path):
    spec = unlocked(policy_lib.load(PRESETS / preset).spec)
    built, lay = build(spec.character_desc, scene=spec.scene.type,
                               scene_options=spec.scene.options, pose_deg=spec.initial_pose,
                               locks=spec.locks, sim_dt=spec.physics.sim_dt)
    m, patches = _written(spec, tmp_path / "out")
    for size in ("nq", "nv", "nu", "nbody", "nsensordata"):
        assert getattr(m, size) == getattr(built, size)
    np.testing.assert_array_equal(m.qpos0, built.qpos0)
    assert "jnt_range" in patches  # 6 significant digits in the MJCF
    if preset == "squat":
        assert "eq_data" in patches  # the feet's world anchors
    web_export.apply_patches(m, patches)
    states = []
    for model in (built, m):
        d = mujoco.MjData(model)
        d.qpos[:] = lay.qpos0
        d.qvel[:] = np.random.default_rng(0).normal(0, 0.5, model.nv)
        mujoco.mj_step(model, d)
        states.append(d.qpos.copy())
    np.testing.assert_array_equal(states[0], states[1])


def test_assets_are_copied_beside_the_scene(tmp_path):
    src = tmp_path / "src"
    (src / "meshes").mkdir(parents=True)
    corners = [(x, y, z) for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)]
    (src / "meshes" / "box.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners) +
                                            "f 1 2 3\nf 1 3 5\nf 2 4 6\nf 5 6 7\n")
    (src / "m.xml").write_text(
        '<mujoco><compiler meshdir="meshes"/><asset><mesh name="box" file="box.obj"/></asset>'
        '<worldbody><body><freejoint/><geom type="mesh" mesh="box"/></body></worldbody></mujoco>')
    spec = mujoco.MjSpec.from_file(str(src / "m.xml"))
    built = spec.compile()
    out = tmp_path / "out"
    out.mkdir()
    assert web_export.relocate_assets(spec, out) == ["0_box.obj"]
    (out / "scene.xml").write_text(spec.to_xml())
    shutil.rmtree(src)
    m = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    np.testing.assert_array_equal(m.mesh_vert, built.mesh_vert)


def _page_step(m, d, ctrl, force_limit, substeps):
    """The manifest's control step, in plain MuJoCo."""
    m.actuator_forcerange[:, 0], m.actuator_forcerange[:, 1] = -force_limit, force_limit
    d.ctrl[:] = ctrl
    for _ in range(substeps):
        mujoco.mj_step(m, d)
    mujoco.mj_step1(m, d)


def _page_reset(m, d):
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "init"))
    mujoco.mj_step1(m, d)


def test_the_manifest_loop_is_the_backend_bit_for_bit(tmp_path):
    """scene.xml, patched, stepped as the manifest's loop says, gives the CPU backend's
    arrays exactly (reset included)."""
    spec = unlocked(policy_lib.load(PRESETS / "squat").spec)
    tables = env_lib.tables(spec)
    st = tables.static
    backend = CpuBackend(tables.model, tables.layout, 1, tables.substeps)
    m, patches = _written(spec, tmp_path / "out")
    web_export.apply_patches(m, patches)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for k in range(12):
        if k in (0, 6):
            _page_reset(m, d)
            backend.reset([0], tables.layout.qpos0[None], tables.layout.qvel0[None])
        raw = backend.raw()
        for name in web_export.RAW_INPUTS:
            np.testing.assert_array_equal(getattr(d, name), getattr(raw, name)[0], err_msg=name)
        _, pd_target, strength = env_lib.controls(st, rng.uniform(-1, 1, (1, st.actions.dim)))
        backend.step(pd_target, strength)
        ctrl, limit = np.zeros(m.nu), np.zeros(m.nu)
        ctrl[tables.layout.actuator_ids] = pd_target[0]
        limit[tables.layout.actuator_ids] = (np.clip(strength[0], 0, 1)[tables.layout.dof_joint]
                                             * tables.layout.torque_limit[tables.layout.dof_joint])
        _page_step(m, d, ctrl, limit, tables.substeps)


# -- the folder, the command, the studio ----------------------------------------------

@pytest.fixture
def exported(small_run, page, tmp_path):
    out = tmp_path / "web"
    assert main(["export", str(small_run), "--web", str(out)]) == 0
    return out


def _play_page(folder, steps: int) -> dict:
    """The page's loop (the manifest's) in Python: scene.xml, policy.onnx, the targets
    held at channel_defaults."""
    man = json.loads((folder / "anima-web.json").read_text())
    m = mujoco.MjModel.from_xml_path(str(folder / man["scene"]["file"]))
    web_export.apply_patches(m, man["scene"]["patches"])
    d = mujoco.MjData(m)
    session = ort.InferenceSession(str(folder / man["graph"]["file"]), providers=["CPUExecutionProvider"])
    target = np.asarray([man["channel_defaults"]], np.float32)
    rows = {"obs": [], "actions": [], "qpos": []}
    _page_reset(m, d)
    out, t = _run_graph(session, _Raw(d), target), 0
    for _ in range(steps):
        rows["obs"].append(out["obs"][0])
        rows["actions"].append(out["actions"][0])
        rows["qpos"].append(d.qpos.copy())
        _page_step(m, d, out["ctrl"][0], out["force_limit"][0], man["substeps"])
        t += 1
        out = _run_graph(session, _Raw(d), target)
        if out["fallen"][0] > 0 or t >= man["max_steps"]:
            _page_reset(m, d)
            out, t = _run_graph(session, _Raw(d), target), 0
    return {k: np.asarray(v) for k, v in rows.items()}


class _Raw:
    """One MjData's arrays with a batch of one, as the graph takes them."""

    def __init__(self, d):
        for name in web_export.RAW_INPUTS:
            setattr(self, name, getattr(d, name)[None])


def test_folder_and_manifest(exported, small_run):
    names = sorted(p.name for p in exported.iterdir())
    assert names == ["anima-web.json", "assets", "index.html", "policy.onnx", "scene.xml"]
    man = json.loads((exported / "anima-web.json").read_text())
    pol = policy_lib.load(small_run)
    lay = env_lib.tables(pol.spec).layout
    assert (man["format"], man["format_version"], man["mujoco_python"]) == ("anima-web", 1, mujoco.__version__)
    assert (man["ctrl_dt"], man["sim_dt"], man["substeps"], man["max_steps"]) == (0.025, 0.005, 5, 400)
    assert (man["nq"], man["nv"], man["nu"], man["nbody"]) == (lay.nq, lay.nv, lay.nu, lay.nbody)
    assert man["init"] == {"qpos": lay.qpos0.tolist(), "qvel": lay.qvel0.tolist()}
    assert man["channels"] == ["CoMVelX", "LeftHand.x", "LeftHand.y", "LeftHand.z"]
    lo, hi = [0, 0.2, 0.1, 0.8], [2, 0.5, 0.4, 1.4]
    assert all(a <= v <= b for a, v, b in zip(lo, man["channel_defaults"], hi))
    assert man["body_ids"]["pelvis"] == 1 and man["follow_body"] == "pelvis"
    assert list(man["body_ids"]) == man["hello"]["bodies"]
    assert [i["name"] for i in man["graph"]["inputs"]] == list(web_export.RAW_INPUTS) + ["target"]


def test_hello_is_the_studio_play_hello(exported, small_run):
    from anima.studio.play import PlaySession

    session = PlaySession(policy_lib.load(small_run))
    try:
        want = json.loads(json.dumps(session.hello()))
    finally:
        session.close()
    assert json.loads((exported / "anima-web.json").read_text())["hello"] == want


@pytest.mark.slow
def test_the_page_loop_in_python_follows_the_reference(exported, small_run):
    """The folder alone (scene.xml, policy.onnx, the manifest), played as the page plays it,
    follows _web_reference.reference until float32 differences grow (the start, and the
    reset after the first fall)."""
    got, want = _play_page(exported, 40), reference(small_run, 40 * 0.025, {})
    np.testing.assert_allclose(got["qpos"][:10], want["qpos"][:10], atol=1e-4)
    np.testing.assert_allclose(got["obs"][:10], want["obs"][:10], atol=1e-3)
    np.testing.assert_allclose(got["actions"][:10], want["actions"][:10], atol=1e-3)


def test_force_replaces_and_refusals_are_one_line(exported, small_run, page, capsys, tmp_path):
    capsys.readouterr()
    cases = [
        (["--web", str(exported)], "the folder is not empty (--force replaces it)"),
        (["--web", str(tmp_path / "no" / "web")], "does not exist"),
        (["--web", str(exported / "index.html")], "is a file; give a folder"),
        ([], "one of the arguments --onnx --web is required"),
        (["--web", str(tmp_path / "w"), "--onnx", str(tmp_path / "p.onnx")], "not allowed with"),
    ]
    for args, message in cases:
        assert main(["export", str(small_run), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    (exported / "stale.txt").write_text("from before")
    assert main(["export", str(small_run), "--web", str(exported), "--force"]) == 0
    assert "MB" in capsys.readouterr().out and not (exported / "stale.txt").exists()
    assert not [p for p in exported.parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


def test_a_missing_page_says_make_web(small_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(web_export, "PAGE", tmp_path / "not-built")
    assert main(["export", str(small_run), "--web", str(tmp_path / "web")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "make web" in err
    assert not (tmp_path / "web").exists()


def test_studio_gives_the_folder_as_a_zip(small_run, page, tmp_path):
    from starlette.testclient import TestClient

    from anima.studio import create_app

    ws = tmp_path / "ws"
    app = create_app(ws)
    shutil.copytree(small_run, ws / "runs" / "mine")
    with TestClient(app) as client:
        r = client.get("/api/runs/mine/web-export.zip")
        assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
        assert 'filename="mine-web.zip"' in r.headers["content-disposition"]
        zip_path = tmp_path / "got.zip"
        zip_path.write_bytes(r.content)
        with zipfile.ZipFile(zip_path) as z:
            names = set(z.namelist())
        assert {"mine-web/index.html", "mine-web/policy.onnx", "mine-web/scene.xml",
                "mine-web/anima-web.json", "mine-web/assets/main.js"} <= names
        assert client.get("/api/runs/nothing/web-export.zip").status_code == 404
        assert client.get("/api/runs/..%2Fx/web-export.zip").status_code in (400, 404)
    assert not [p for p in ws.iterdir() if p.name.startswith(".web-export-")]


@pytest.mark.slow
def test_velocity_run_folder_is_within_budget(tmp_path, capsys):
    if not (web_export.PAGE / "index.html").is_file():
        pytest.skip("the page is not built (make web)")
    out = tmp_path / "web"
    assert main(["export", str(PRESETS / "velocity-run"), "--web", str(out)]) == 0
    size = web_export.folder_size(out)
    print(f"velocity-run web export: {size / 1e6:.2f} MB")
    assert size < web_export.SIZE_BUDGET
