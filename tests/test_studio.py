"""The studio's server: the API, the workspace sandbox, the play and metrics sockets."""

import json
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("starlette")
from starlette.testclient import TestClient  # noqa: E402

from anima import cli as cli_lib  # noqa: E402
from anima import spec as spec_lib  # noqa: E402
from anima.studio import create_app  # noqa: E402

from _runs import make_run  # noqa: E402

SPEC = {
    "character": "walker",
    "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 2.0, "generation": "sweep"}],
    "rewards": [{"label": "HeadHeightRelFeet", "objective": "maximize", "tol_min": 0.0,
                 "tol_max": 1.5, "priority": 0.4}],
    "symmetry": {"thighs": "A", "shins": "A"},
}

# A tiny learner: 8 characters x 8 steps per iteration, arms only (as tests/test_train.py's).
TINY = """\
character: walker
realtime_positions:
  - {label: LeftHand, min: [0.1, 0.1, 0.9], max: [0.5, 0.5, 1.5], generation: random_at_episode_start}
locks: {pelvis: [rotation, translation], spine: [rotation, translation]}
termination: {head_below: null, ground_contact: false, max_seconds: 2.0}
training: {preset: fast, envs: 8, unroll: 8, batch_size: 32, hidden: [16, 16], epochs: 1}
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A workspace with one untrained run ("r1"), a folder beside it that must stay
    untouched, and a client."""
    base = tmp_path_factory.mktemp("studio")
    outside = base / "outside"
    outside.mkdir()
    (outside / "secret.yaml").write_text("character: walker\n")
    ws = base / "ws"
    app = create_app(ws)
    make_run(ws / "runs" / "r1")
    # as the page does: a request that changes state carries its Origin
    with TestClient(app, headers={"origin": "http://testserver"}) as client:
        yield client, ws, outside


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- the command ----------------------------------------------------------------

def test_parser_defaults_to_localhost():
    args = cli_lib.build_parser().parse_args(["studio"])
    assert (args.host, args.port, args.workspace) == ("127.0.0.1", 8765, "studio-workspace")
    args = cli_lib.build_parser().parse_args(["studio", "--host", "0.0.0.0", "--port", "9000",
                                              "--workspace", "w"])
    assert (args.host, args.port, args.workspace) == ("0.0.0.0", 9000, "w")


def test_workspace_created(env):
    _, ws, _ = env
    assert all((ws / d).is_dir() for d in ("specs", "poses", "runs"))


def test_index_and_static(env):
    client, _, _ = env
    r = client.get("/")
    assert r.status_code == 200 and "Anima studio" in r.text
    assert client.get("/index.html").status_code == 200
    routes = client.get("/api").json()["routes"]
    assert "WS /ws/play/{run}" in routes and "POST /api/check" in routes
    assert client.get("/api/nothing").status_code == 404


# -- the sandbox --------------------------------------------------------------------

TRAVERSALS = [
    "%2e%2e/outside/secret.yaml",
    "%2E%2E%2Foutside%2Fsecret.yaml",
    "..%2f..%2foutside%2fsecret.yaml",
    "a/%2e%2e/%2e%2e/x.yaml",
    "/etc/passwd.yaml",                 # the route's path is then "//etc/passwd.yaml"
    "%2Fetc%2Fpasswd.yaml",
    "x%00.yaml",
    "..\\..\\x.yaml",
    ".hidden.yaml",
]


@pytest.mark.parametrize("path", TRAVERSALS)
def test_traversal_refused(env, path):
    client, ws, outside = env
    before = _snapshot(outside), _snapshot(ws.parent)
    for method in ("GET", "PUT", "DELETE"):
        kw = {"json": SPEC} if method == "PUT" else {}
        r = client.request(method, f"/api/specs/{path}", **kw)
        assert r.status_code == 400, (method, path, r.status_code, r.text)
        assert r.json()["error"].startswith("path:")
    assert (_snapshot(outside), _snapshot(ws.parent)) == before


def test_symlink_out_refused(env):
    client, ws, outside = env
    link = ws / "specs" / "out"
    link.symlink_to(outside, target_is_directory=True)
    filelink = ws / "specs" / "leak.yaml"
    filelink.symlink_to(outside / "secret.yaml")
    before = _snapshot(outside)
    try:
        for path in ("out/secret.yaml", "out/new.yaml", "leak.yaml"):
            for method in ("GET", "PUT", "DELETE"):
                kw = {"json": SPEC} if method == "PUT" else {}
                r = client.request(method, f"/api/specs/{path}", **kw)
                assert r.status_code == 400, (method, path, r.text)
                assert "outside the workspace" in r.json()["error"]
        listed = [s["path"] for s in client.get("/api/specs").json()]
        assert "leak.yaml" not in listed and not any(p.startswith("out/") for p in listed)
        # a run name that is a link out
        (ws / "runs" / "away").symlink_to(outside, target_is_directory=True)
        assert client.get("/api/runs/away/metrics").status_code == 400
        assert client.post("/api/runs", json={"spec": "x.yaml", "name": "away"}).status_code in (400, 404)
    finally:
        link.unlink()
        filelink.unlink()
        (ws / "runs" / "away").unlink(missing_ok=True)
    assert _snapshot(outside) == before


@pytest.mark.parametrize("name", ["..", "%2e%2e", "a%2Fb", "x%00", ".git"])
def test_bad_names_refused(env, name):
    client, _, _ = env
    assert client.get(f"/api/runs/{name}/metrics").status_code in (400, 404)
    r = client.put(f"/api/poses/{name}", json={})
    assert r.status_code in (400, 404, 405)
    if r.status_code == 400:
        assert "error" in r.json()


def test_plugins_outside_refused(env):
    client, _, outside = env
    (outside / "evil.py").write_text("raise SystemExit('ran')\n")
    for plugin in ("../../outside/evil.py", str(outside / "evil.py"), "os"):
        r = client.post("/api/check", json={**SPEC, "plugins": [plugin]})
        assert r.status_code == 422 and r.json()["path"] == "plugins[0]", r.text
    r = client.post("/api/check", json={**SPEC, "poses": "../../outside/secret.yaml"})
    assert r.status_code == 422 and r.json()["path"] == "poses"


# -- reference data and presets ----------------------------------------------------

def test_labels_character_presets(env):
    client, ws, _ = env
    labels = client.get("/api/labels").json()
    assert {"name", "kind", "unit", "description"} <= set(labels[0])
    assert "CoMVelX" in [l["name"] for l in labels]
    char = client.get("/api/character").json()
    assert len(char["bodies"]) == 16 and len(char["dofs"]) == 26
    dof = next(d for d in char["dofs"] if d["name"] == "left_shin_flex")
    assert dof["range_deg"] == [0.0, 120.0] and dof["mirror"] == 1
    assert char["limb_pairs"]["thighs"] == {"left": "left_thigh", "right": "right_thigh"}
    assert "crouch" in char["poses"]
    names = [p["name"] for p in client.get("/api/presets").json()]
    assert "velocity-run" in names
    p = client.get("/api/presets/velocity-run").json()
    assert p["readonly"] and p["report"]["obs_dim"] > 0
    assert client.put("/api/presets/velocity-run", json=SPEC).status_code == 405
    assert client.get("/api/presets/nope").status_code == 404
    r = client.post("/api/presets/velocity-run/copy", json={"path": "copies/vr.yaml"})
    assert r.status_code == 201
    assert spec_lib.load(ws / "specs" / "copies" / "vr.yaml") == spec_lib.load(
        Path(cli_lib.__file__).parent.parent / "presets" / "velocity-run.yaml")
    assert client.post("/api/presets/velocity-run/copy", json={"path": "copies/vr.yaml"}).status_code == 409


# -- check and specs --------------------------------------------------------------------

def test_check_tolerance_error(env):
    client, _, _ = env
    bad = {**SPEC, "rewards": [SPEC["rewards"][0],
                               {"label": "CoMVelX", "objective": "maximize", "tol_min": 2.0,
                                "tol_max": 0.5, "priority": 0.3}]}
    r = client.post("/api/check", json=bad)
    assert r.status_code == 422
    assert r.json() == {"error": "rewards[1].tol_max: must be greater than tol_min (got 0.5 <= 2.0)",
                        "path": "rewards[1].tol_max",
                        "rule": "must be greater than tol_min (got 0.5 <= 2.0)"}
    with pytest.raises(spec_lib.SpecError) as exc:  # the same as anima check
        spec_lib.from_dict(bad)
    assert str(exc.value) == r.json()["error"]
    r = client.post("/api/check", content=yaml.safe_dump(bad), headers={"content-type": "application/yaml"})
    assert r.status_code == 422 and r.json()["path"] == "rewards[1].tol_max"


def test_check_ok_is_check_report(env):
    client, _, _ = env
    r = client.post("/api/check", json=SPEC)
    assert r.status_code == 200
    assert r.json() == json.loads(json.dumps(spec_lib.check_report(spec_lib.from_dict(SPEC))))
    r = client.post("/api/check", content="rewards: [", headers={"content-type": "application/yaml"})
    assert r.status_code == 422 and r.json()["error"].startswith("invalid YAML")
    assert client.post("/api/check", content="{not json").status_code == 400


def test_put_spec_roundtrips(env, capsys):
    client, ws, _ = env
    r = client.put("/api/specs/mine/run.yaml", json=SPEC)
    assert r.status_code == 201, r.text
    path = ws / "specs" / "mine" / "run.yaml"
    assert spec_lib.load(path) == spec_lib.from_dict(SPEC)
    assert cli_lib.main(["check", str(path)]) == 0
    capsys.readouterr()
    got = client.get("/api/specs/mine/run.yaml").json()
    assert spec_lib.from_dict(got["spec"]) == spec_lib.from_dict(SPEC)
    assert got["yaml"] == path.read_text()
    assert {"path": "mine/run.yaml"} in client.get("/api/specs").json()
    # YAML text in, same result; overwrite is 200
    r = client.put("/api/specs/mine/run.yaml", content=yaml.safe_dump(SPEC),
                   headers={"content-type": "application/yaml"})
    assert r.status_code == 200 and spec_lib.load(path) == spec_lib.from_dict(SPEC)
    # an invalid spec is not written
    before = path.read_bytes()
    bad = {**SPEC, "symmetry": {"thighs": "Q"}}
    r = client.put("/api/specs/mine/run.yaml", json=bad)
    assert r.status_code == 422 and r.json()["path"].startswith("symmetry")
    assert path.read_bytes() == before
    assert client.put("/api/specs/mine/run.txt", json=SPEC).status_code == 400
    assert client.delete("/api/specs/mine/run.yaml").status_code == 200
    assert not path.exists()
    assert client.get("/api/specs/mine/run.yaml").status_code == 404


# -- poses -----------------------------------------------------------------------------------

def test_poses(env):
    client, ws, _ = env
    pose = {"left_shin_flex": 45.0, "right_thigh_flex": -30}
    r = client.put("/api/poses/kneel", json=pose)
    assert r.status_code == 201
    assert client.get("/api/poses/kneel").json()["pose"] == {"left_shin_flex": 45.0, "right_thigh_flex": -30.0}
    assert client.get("/api/poses/crouch").json()["builtin"] is True
    assert "kneel" in client.get("/api/poses").json()["saved"]
    r = client.put("/api/poses/kneel", json={"left_shin_flex": 130})
    assert r.status_code == 422 and r.json()["path"] == "left_shin_flex"
    assert "0..120" in r.json()["rule"]
    r = client.put("/api/poses/kneel", json={"left_knee": 10})
    assert r.status_code == 422 and r.json()["path"] == "left_knee"
    # a spec can use the saved poses through the library file
    spec = {**SPEC, "poses": "../poses/_library.yaml", "initial_pose": "kneel"}
    r = client.put("/api/specs/kneeling.yaml", json=spec)
    assert r.status_code == 201, r.text
    assert spec_lib.load(ws / "specs" / "kneeling.yaml").initial_pose["left_shin_flex"] == 45.0


# -- play ------------------------------------------------------------------------------------

def _frames(socket, n):
    """The next ``n`` frames (other messages collected apart)."""
    frames, other = [], []
    while len(frames) < n:
        m = socket.receive_json()
        (frames if m["type"] == "frame" else other).append(m)
    return frames, other


def _until(socket, kind):
    for _ in range(200):
        m = socket.receive_json()
        if m["type"] == kind:
            return m
    raise AssertionError(f"no {kind} message")


@pytest.mark.slow
def test_play_streams_and_steers(env):
    client, _, _ = env
    with client.websocket_connect("/ws/play/r1") as ws:
        hello = ws.receive_json()
        assert hello["type"] == "hello" and hello["ctrl_dt"] == 0.025
        assert {"type", "size", "body", "pos", "quat", "rgba"} <= set(hello["geoms"][0])
        assert any(g["body"] == "pelvis" for g in hello["geoms"])
        _frames(ws, 5)  # warm
        t0 = time.perf_counter()
        frames, _ = _frames(ws, 60)
        rate = 60 / (time.perf_counter() - t0)
        assert rate >= 30, rate
        f = frames[-1]
        assert len(f["bodies"]) == 16 and len(f["bodies"]["pelvis"]) == 7
        assert set(f["values"]) == {"CoMVelX", "LeftHand"} and f["values"]["CoMVelX"] is not None
        ws.send_json({"type": "set", "label": "CoMVelX", "value": 1.5})
        assert _until(ws, "ack")["of"] == "set"
        frames, _ = _frames(ws, 3)
        assert all(fr["targets"]["CoMVelX"] == 1.5 for fr in frames[1:])
        assert "CoMVelX" in frames[-1]["held"]
        ws.send_json({"type": "set", "label": "LeftHand", "value": [0.3, 0.2, 1.1]})
        ws.send_json({"type": "set", "label": "LeftHand.z", "value": 1.3})
        frames, _ = _frames(ws, 4)
        assert frames[-1]["targets"]["LeftHand"] == pytest.approx([0.3, 0.2, 1.3], abs=1e-5)
        ws.send_json({"type": "push", "force": [800.0, 0.0, 0.0]})
        ws.send_json({"type": "pause"})
        _until(ws, "ack")
        paused, _ = _frames(ws, 4)
        assert paused[-1]["paused"] and paused[-1]["step"] == paused[-2]["step"]
        ws.send_json({"type": "reset"})
        ws.send_json({"type": "resume"})
        frames, _ = _frames(ws, 4)
        assert not frames[-1]["paused"] and frames[-1]["t"] < 0.2
        assert frames[-1]["targets"]["CoMVelX"] == 1.5  # held across the reset


BAD_MESSAGES = [
    ("not json", "not valid JSON"),
    ("[1, 2]", "JSON object"),
    (json.dumps({"type": "fly"}), "type"),
    (json.dumps({"type": "set", "label": "CoMVelX"}), "value"),
    (json.dumps({"type": "set", "label": "CoMVelX", "value": "fast"}), "value"),
    (json.dumps({"type": "set", "label": "Nope", "value": 1.0}), "not a real-time item"),
    (json.dumps({"type": "set", "label": "CoMVelX", "value": [1, 2, 3]}), "scalar"),
    (json.dumps({"type": "push", "force": [1e9, 0, 0]}), "force"),
    (json.dumps({"type": "push", "force": [1, 2]}), "force"),
    (json.dumps({"type": "pause", "extra": 1}), "extra"),
    ('{"type": "set", "label": "CoMVelX", "value": NaN}', "value"),
    ("x" * (64 * 1024 + 1), "too large"),
    (json.dumps({"type": "set", "label": "CoMVelX", "value": 1.0, "pad": "y" * 70000}), "too large"),
]


@pytest.mark.slow
def test_play_bad_messages_keep_connection(env):
    client, _, _ = env
    with client.websocket_connect("/ws/play/r1") as ws:
        assert ws.receive_json()["type"] == "hello"
        for text, fragment in BAD_MESSAGES:
            ws.send_text(text)
            err = _until(ws, "error")
            assert fragment in err["error"], (text[:60], err)
        ws.send_bytes(b"\xff\xfe")
        assert "JSON" in _until(ws, "error")["error"]
        frames, _ = _frames(ws, 3)  # still streaming
        ws.send_json({"type": "set", "label": "CoMVelX", "value": 0.5})
        assert _until(ws, "ack")["of"] == "set"
        frames, _ = _frames(ws, 3)
        assert frames[-1]["targets"]["CoMVelX"] == 0.5


@pytest.mark.slow
def test_two_sockets_on_one_run(env):
    client, _, _ = env
    with client.websocket_connect("/ws/play/r1") as a, client.websocket_connect("/ws/play/r1") as b:
        assert a.receive_json()["type"] == "hello" and b.receive_json()["type"] == "hello"
        a.send_json({"type": "set", "label": "CoMVelX", "value": 1.75})
        assert _until(a, "ack")["of"] == "set"  # past the frames queued before it (one socket may start sooner)
        for _ in range(3):
            fa, _ = _frames(a, 10)
            fb, _ = _frames(b, 10)
        assert fa[-1]["step"] > 20 and fb[-1]["step"] > 20
        assert fa[-1]["targets"]["CoMVelX"] == 1.75  # separate simulations: b is not steered
        assert "CoMVelX" not in fb[-1]["held"]


def test_play_unknown_run(env):
    client, _, _ = env
    with client.websocket_connect("/ws/play/nope") as ws:
        assert "not a run directory" in ws.receive_json()["error"]
    with client.websocket_connect("/ws/play/%2e%2e") as ws:
        assert ws.receive_json()["type"] == "error"


def test_geoms_endpoint(env):
    client, _, _ = env
    g = client.get("/api/play/r1/geoms").json()
    assert len(g["bodies"]) == 16
    assert {g_["body"] for g_ in g["geoms"]} - {None} <= set(g["bodies"])
    assert any(x["type"] == "plane" for x in g["geoms"])


# -- training runs ------------------------------------------------------------------------------

@pytest.mark.slow
def test_train_via_api(env):
    """A tiny run (4096 steps) started through the API reports over the metrics socket;
    a long one is stopped with SIGINT and writes its checkpoint."""
    client, ws, _ = env
    assert client.put("/api/specs/tiny.yaml", content=TINY,
                      headers={"content-type": "application/yaml"}).status_code == 201
    r = client.post("/api/runs", json={"spec": "tiny.yaml", "name": "t1", "steps": 4096})
    assert r.status_code == 202, r.text
    r = client.post("/api/runs", json={"spec": "tiny.yaml", "name": "long", "steps": 10_000_000})
    assert r.status_code == 202, r.text
    assert client.post("/api/runs", json={"spec": "tiny.yaml", "name": "t1"}).status_code == 409
    assert client.post("/api/runs", json={"spec": "nope.yaml", "name": "t2"}).status_code == 404
    assert client.post("/api/runs", json={"spec": "tiny.yaml", "name": "t2", "steps": -1}).status_code == 400
    runs = {r["name"]: r for r in client.get("/api/runs").json()}
    assert runs["t1"]["status"] == "running"
    rows = []
    deadline = time.monotonic() + 60
    statuses = []
    with client.websocket_connect("/ws/runs/t1/metrics") as sock:
        while not rows and time.monotonic() < deadline:
            m = sock.receive_json()
            if m["type"] == "metrics":
                rows += m["rows"]
            elif m["type"] == "status":
                statuses.append(m["status"])
                if m["status"] == "stopped":
                    break  # finished: its rows came before, else the endpoint has them
    if not rows:
        rows = client.get("/api/runs/t1/metrics").json()["rows"]
    assert rows, client.get("/api/runs/t1").json()["log_tail"]
    assert rows and rows[-1]["step"] == 4096 and "Environment/Cumulative Reward" in rows[-1]
    got = client.get("/api/runs/t1/metrics?since=0").json()
    assert got["rows"] == rows and got["next"] == len(rows)
    assert client.get(f"/api/runs/t1/metrics?since={len(rows)}").json()["rows"] == []
    # continue t1 a little (the run's own spec.yaml); meanwhile stop the long run once its
    # loop has begun (its TensorBoard file appears just before the signal handler)
    deadline = time.monotonic() + 30
    while client.get("/api/runs/t1").json()["status"] == "running" and time.monotonic() < deadline:
        time.sleep(0.2)
    assert client.get("/api/runs/t1").json()["returncode"] == 0
    r = client.post("/api/runs", json={"name": "t1", "resume": True, "steps": 4096 + 64})
    assert r.status_code == 202, r.text
    deadline = time.monotonic() + 30
    while not list((ws / "runs" / "long").glob("events.out.tfevents*")) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(0.5)
    assert client.post("/api/runs/long/stop").status_code == 202
    deadline = time.monotonic() + 30
    while client.get("/api/runs/long").json()["status"] == "running" and time.monotonic() < deadline:
        time.sleep(0.2)
    info = client.get("/api/runs/long").json()
    assert info["status"] == "stopped" and info["returncode"] == 130, info["log_tail"]
    assert not info["finished"] and info["steps_total"] == 10_000_000
    assert info["has_checkpoint"]
    assert client.post("/api/runs/long/stop").status_code == 409
    deadline = time.monotonic() + 120  # a new trainer process: imports, compiles (a busy 2-core machine)
    while client.get("/api/runs/t1").json()["status"] == "running" and time.monotonic() < deadline:
        time.sleep(0.2)
    info = client.get("/api/runs/t1").json()
    assert info["returncode"] == 0 and info["step"] == 4096 + 64, info["log_tail"]
    assert info["finished"] and info["steps_total"] == 4096 + 64
    with client.websocket_connect("/ws/runs/t1/metrics?since=1") as sock:
        m = _until(sock, "metrics")
        assert [r["step"] for r in m["rows"]] == [4096 + 64] and m["next"] == 2
    # a finished run plays
    with client.websocket_connect("/ws/play/t1") as sock:
        assert sock.receive_json()["type"] == "hello"
        frames, _ = _frames(sock, 2)
        assert "LeftHand" in frames[-1]["values"]


@pytest.mark.slow
def test_play_horizontal_target_and_release(env, tmp_path):
    client, ws, _ = env
    make_run(ws / "runs" / "path", text="""
realtime_positions: [{label: Pelvis, min: [-1, -1, 0], max: [1, 1, 0], horizontal_only: true,
                      generation: random_during_episode}]
rewards: [{label: HeadHeightRelFeet, objective: maximize, tol_min: 0, tol_max: 1.5, priority: 0.4}]
""")
    with client.websocket_connect("/ws/play/path") as sock:
        hello = sock.receive_json()
        assert hello["items"][0]["horizontal_only"] is True
        sock.send_json({"type": "set", "label": "Pelvis", "value": [2.0, -0.5]})
        assert _until(sock, "ack")["of"] == "set"
        frames, _ = _frames(sock, 3)
        assert frames[-1]["targets"]["Pelvis"][:2] == [2.0, -0.5]
        assert sorted(frames[-1]["held"]) == ["Pelvis.x", "Pelvis.y"]
        sock.send_json({"type": "release", "label": "Pelvis"})
        assert _until(sock, "ack")["of"] == "release"
        frames, _ = _frames(sock, 3)
        assert frames[-1]["held"] == []
    with client.websocket_connect("/ws/play/r1") as sock:  # [x, y] only for horizontal items
        sock.receive_json()
        sock.send_json({"type": "set", "label": "LeftHand", "value": [0.3, 0.2]})
        assert "horizontal_only" in _until(sock, "error")["error"]


@pytest.mark.slow
def test_studio_command_serves_on_localhost(tmp_path):
    import socket
    import subprocess
    import sys
    import urllib.request

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "anima.cli", "studio", "--port", str(port),
                             "--workspace", str(tmp_path / "w")], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}/" in line
        deadline = time.monotonic() + 20
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/labels", timeout=2) as r:
                    assert any(l["name"] == "CoMVelX" for l in json.load(r))
                break
            except OSError:
                assert time.monotonic() < deadline and proc.poll() is None
                time.sleep(0.2)
        assert all((tmp_path / "w" / d).is_dir() for d in ("specs", "poses", "runs"))
    finally:
        proc.terminate()
        proc.wait(10)


def test_cross_origin_refused(env):
    client, ws, _ = env
    evil = {"origin": "http://evil.example"}
    r = client.post("/api/presets/velocity-run/copy", json={"path": "evil.yaml"}, headers=evil)
    assert r.status_code == 403 and "cross-origin" in r.json()["error"]
    assert not (ws / "specs" / "evil.yaml").exists()
    assert client.get("/api/labels", headers={"origin": "http://testserver"}).status_code == 200
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect) as exc:
        with client.websocket_connect("/ws/play/r1", headers=evil) as sock:
            sock.receive_json()
    assert exc.value.code == 1008
    local = TestClient(create_app(ws, allowed_hosts=("127.0.0.1", "localhost")),
                       base_url="http://localhost:8765")
    assert local.get("/api/labels").status_code == 200
    assert local.get("/api/labels", headers={"host": "rebound.example:8765"}).status_code == 403


# -- the page's helpers: geoms and forward kinematics without a run ------------------------------

def test_character_geoms(env):
    client, _, _ = env
    out = client.get("/api/character/geoms?name=walker").json()
    assert out["bodies"][0] == "pelvis" and len(out["bodies"]) == 16
    moving = {g["body"] for g in out["geoms"] if g["body"] is not None}
    assert moving == set(out["bodies"])
    assert any(g["type"] == "plane" and g["body"] is None for g in out["geoms"])
    assert client.get("/api/character/geoms?name=nobody").status_code == 404


def test_character_fk(env):
    client, _, _ = env
    stand = client.post("/api/character/fk?name=walker", json={}).json()["bodies"]
    assert set(stand) == set(client.get("/api/character").json()["bodies"])
    assert all(len(v) == 7 for v in stand.values())
    assert stand["head"][2] > stand["pelvis"][2] > stand["left_foot"][2]  # z up
    dof = next(d for d in client.get("/api/character").json()["dofs"]
               if d["name"].startswith("left_upper_arm"))
    lo, hi = dof["range_deg"]
    moved = client.post("/api/character/fk", json={"pose": {dof["name"]: hi}}).json()["bodies"]
    assert moved["left_hand"] != stand["left_hand"] and moved["right_hand"] == pytest.approx(
        stand["right_hand"], abs=1e-6)
    r = client.post("/api/character/fk", json={dof["name"]: hi + 50})
    assert r.status_code == 422 and r.json()["path"] == dof["name"]
    r = client.post("/api/character/fk", json={"no_such_dof": 1})
    assert r.status_code == 422 and r.json()["path"] == "no_such_dof"


def test_fallback_page_when_not_built(env, monkeypatch):
    from anima.studio import server

    client, _, _ = env
    monkeypatch.setattr(server, "STATIC", Path("/nonexistent-anima-static"))
    r = client.get("/")
    assert r.status_code == 200 and "not built" in r.text and "make web" in r.text
    assert client.get("/index.html").status_code == 200
    r = client.get("/assets/index.js")
    assert r.status_code == 404 and "not built" in r.json()["error"]
    assert client.get("/api/nothing").status_code == 404


def test_scenes(env):
    client, _, _ = env
    out = client.get("/api/scenes").json()
    assert out["flat"] == {} and out["stairs"]["steps"] == 10 and "door_width" in out["doors"]


def _metrics(run, *steps, partial=False):
    rows = [{"step": s, "Perf/steps_per_s": 1000.0 + s / 1000, "Environment/Cumulative Reward": s / 1e4}
            for s in steps]
    text = "".join(json.dumps(r) + "\n" for r in rows)
    (run / "metrics.jsonl").write_text(text + ('{"step": 99' if partial else ""))


def test_run_progress_from_metrics_and_spec(tmp_path):
    """A run's step, rate and reward are its metrics.jsonl's last complete row; its total
    is its spec's training steps (the trainer's console output is not read)."""
    from anima.ppo.learner import FAST
    from anima.studio.runs import LOGS, Runs

    runs = Runs(tmp_path)
    (tmp_path / LOGS).mkdir()
    a = tmp_path / "a"
    a.mkdir()
    (a / "spec.yaml").write_text("character: walker\ntraining: {preset: fast, steps: 45056}\n")
    _metrics(a, 20480, 40960, partial=True)
    (tmp_path / LOGS / "a.log").write_text("step 19,968/99,999 (20%)  924 steps/s\n")
    info = runs.info("a")
    assert (info["step"], info["steps_total"], info["metrics_rows"]) == (40960, 45056, 2)
    assert info["steps_per_s"] == 1040.96 and info["reward"] == 4.096
    assert info["eta_s"] is None and info["status"] == "stopped"  # not running here
    assert info["finished"] is False  # stopped before its total
    b = tmp_path / "b"
    b.mkdir()
    (b / "spec.yaml").write_text("character: walker\n")  # the preset's steps
    _metrics(b, FAST["steps"] + 1024)
    info = runs.info("b")
    assert info["steps_total"] == FAST["steps"] and info["finished"] is True
    (tmp_path / "c").mkdir()
    info = runs.info("c")
    assert (info["step"], info["steps_total"], info["finished"]) == (None, None, False)


def test_characters_are_looked_up_alike(env):
    client, _, _ = env
    for path in ("/api/character?name=nobody", "/api/character/geoms?name=nobody",
                 "/api/poses?character=nobody", "/api/poses/crouch?character=nobody"):
        r = client.get(path)
        assert r.status_code == 404 and r.json() == {
            "error": "no character 'nobody' (characters: walker, humanoid, quadruped, "
                     "or a descriptor file in the workspace)"}, path
    assert client.get("/api/poses?character=walker").json()["builtin"]["crouch"]


def test_check_resolves_files_against_the_given_path(env):
    client, ws, _ = env
    assert client.put("/api/poses/lean?character=walker", json={"spine_flex": 10}).status_code in (200, 201)
    spec = {**SPEC, "poses": "../../poses/_library.yaml", "initial_pose": "lean"}
    assert client.post("/api/check?path=sub/x.yaml", json=spec).status_code == 200
    r = client.post("/api/check", json=spec)  # from specs/: that file is outside the workspace
    assert r.status_code == 422 and r.json()["path"] == "poses"
    assert client.post("/api/check?path=../x.yaml", json=spec).status_code == 400
    assert client.put("/api/specs/sub/x.yaml", json=spec).status_code == 201
    assert (ws / "specs" / "sub" / "x.yaml").is_file()
    r = client.put("/api/specs/other/y.yaml", json={**spec, "initial_pose": "nope"})
    assert r.status_code == 422 and not (ws / "specs" / "other").exists()  # nothing left behind
    assert client.post("/api/check?path=new/z.yaml", json=spec).status_code == 200
    assert not (ws / "specs" / "new").exists()


# -- the page's spec types ------------------------------------------------------------------------

def _fits(value, schema, defs) -> bool:
    """Whether ``value`` fits ``schema`` (the JSON-schema subset pydantic writes)."""
    if "$ref" in schema:
        return _fits(value, defs[schema["$ref"].rsplit("/", 1)[1]], defs)
    if "anyOf" in schema:
        return any(_fits(value, s, defs) for s in schema["anyOf"])
    if "enum" in schema:
        return value in schema["enum"]
    kind = schema["type"]
    if kind == "object":
        props, extra = schema.get("properties", {}), schema.get("additionalProperties", True)
        return isinstance(value, dict) and set(schema.get("required", ())) <= set(value) and all(
            _fits(v, props[k], defs) if k in props else extra is True or (extra and _fits(v, extra, defs))
            for k, v in value.items())
    if kind == "array":
        items = schema.get("prefixItems") or [schema["items"]] * len(value)
        return isinstance(value, list) and len(items) == len(value) and all(
            _fits(v, s, defs) for v, s in zip(value, items))
    types = {"string": str, "number": (int, float), "integer": int, "boolean": bool, "null": type(None)}
    return isinstance(value, types[kind]) and not (kind in ("number", "integer") and isinstance(value, bool))


def test_page_spec_types_are_current():
    from anima.studio import spec_schema

    stale = "stale: regenerate it with `python -m anima.studio.spec_schema`"
    assert spec_schema.TYPESCRIPT_FILE.read_text() == spec_schema.typescript(
        spec_schema.yaml_form_schema()), stale


def test_spec_schema_describes_the_yaml_form():
    """Every preset's YAML form (to_dict) fits the schema the page's types are written
    from; the model's own fields (base_dir, poses_file, ...) are not in it."""
    from anima.studio.spec_schema import yaml_form_schema

    schema = yaml_form_schema()
    presets = sorted((Path(cli_lib.__file__).parent.parent / "presets").glob("*.yaml"))
    forms = [spec_lib.to_dict(spec_lib.load(p)) for p in presets] + [spec_lib.to_dict(spec_lib.from_dict(SPEC))]
    for form in forms:
        assert _fits(form, schema, schema["$defs"]), form
    assert not _fits({"base_dir": "."}, schema, schema["$defs"])
    assert not _fits({"scene": {"type": "stairs", "steps": "ten"}}, schema, schema["$defs"])
    assert _fits({"scene": "stairs", "initial_pose": {"spine_flex": 10}}, schema, schema["$defs"])


def test_shipped_trained_presets_are_copied_into_a_new_workspace(tmp_path):
    from anima.studio.workspace import Workspace, trained_presets

    presets = tmp_path / "presets"
    presets.mkdir()
    (presets / "reach.yaml").write_text("# a preset file, not a run\n")
    make_run(presets / "reach")
    (presets / "untrained").mkdir()  # a folder without a checkpoint is not a shipped policy
    assert [p.name for p in trained_presets(presets)] == ["reach"]
    ws = Workspace(tmp_path / "ws")
    assert ws.add_trained_presets(presets) == ["reach"]
    run = tmp_path / "ws" / "runs" / "reach"
    assert (run / "spec.yaml").read_text() == (presets / "reach" / "spec.yaml").read_text()
    assert not any(p.name.startswith(".") for p in (tmp_path / "ws" / "runs").iterdir())
    (run / "mine.txt").write_text("a user's file")
    assert ws.add_trained_presets(presets) == []  # an existing run is never overwritten
    assert (run / "mine.txt").exists()
