"""What the studio lets in (docs/reliability.md, "The studio"): the command's port and
address, Host and Origin, the token, frame headers, paths and links, body and message
sizes and shapes, floods of sockets and commands, stopping trainers, plugins."""

import asyncio
import contextlib
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

pytest.importorskip("starlette")
from starlette.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402

from anima import cli as cli_lib  # noqa: E402
from anima import studio as studio_cli  # noqa: E402
from anima.studio import create_app, runs as runs_lib  # noqa: E402
from anima.studio.limits import MAX_BODY, Limits  # noqa: E402

from _runs import make_run  # noqa: E402

ORIGIN = {"origin": "http://testserver"}
SPEC = {"character": "walker",
        "rewards": [{"label": "HeadHeightRelFeet", "objective": "maximize", "tol_min": 0.0,
                     "tol_max": 1.5, "priority": 0.4}]}
LIMITS = Limits(trainers=1, play_sessions=2, metrics_sockets=3)
RESPONSIVE_S = 5.0  # GET /api answers within this on a busy 2-core machine

# A trainer as far as signals go: the first SIGINT lets it finish its iteration (3 s) and
# write a checkpoint; a second one stops it at once without (as anima train's StopFlag).
FAKE_TRAINER = """\
import os, signal, sys, time
run_dir = sys.argv[1]
got = []
def on_signal(signum, frame):
    got.append(signum)
    with open(os.path.join(run_dir, "signals"), "a") as f:
        f.write(f"{signum}\\n")
    if len(got) > 1:
        os._exit(1)
signal.signal(signal.SIGINT, on_signal)
open(os.path.join(run_dir, "started"), "w").write(str(os.getsid(0)))
while not got:
    time.sleep(0.05)
time.sleep(3.0)
os.makedirs(os.path.join(run_dir, "checkpoints"), exist_ok=True)
open(os.path.join(run_dir, "checkpoints", "1.ckpt"), "w").close()
sys.exit(130)
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A workspace with one untrained run ("r1"), a folder beside it that must stay
    untouched, tight limits, and a client that sends the page's Origin."""
    base = tmp_path_factory.mktemp("studio-security")
    outside = base / "outside"
    outside.mkdir()
    (outside / "secret.yaml").write_text("character: walker\n")
    (outside / "secret.jsonl").write_text('{"step": 999, "secret": "leaked"}\n')
    (outside / "evil.py").write_text(f"open({str(outside / 'ran')!r}, 'w').close()\n")
    ws = base / "ws"
    app = create_app(ws, limits=LIMITS)
    make_run(ws / "runs" / "r1")
    with TestClient(app, headers=ORIGIN) as client:
        yield client, ws, outside


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _timed_api(client) -> float:
    t = time.monotonic()
    assert client.get("/api").status_code == 200
    return time.monotonic() - t


def _one_line_error(capsys, argv, fragment):
    assert cli_lib.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err, err


# -- the command ------------------------------------------------------------------------

@pytest.mark.parametrize("port", ["70000", "-1"])
def test_port_out_of_range_is_one_line(tmp_path, capsys, port):
    _one_line_error(capsys, ["studio", "--port", port, "--workspace", str(tmp_path)],
                    "--port must be 0..65535")


def test_busy_port_is_one_line(tmp_path, capsys):
    with socket.create_server(("127.0.0.1", 0)) as busy:
        port = busy.getsockname()[1]
        _one_line_error(capsys, ["studio", "--port", str(port), "--workspace", str(tmp_path)],
                        f"127.0.0.1:{port}: the port is in use")


def test_address_not_of_this_machine_is_one_line(tmp_path, capsys):
    _one_line_error(capsys, ["studio", "--host", "192.0.2.7", "--port", "0",
                             "--workspace", str(tmp_path)], "not an address of this machine")


def test_beyond_loopback_a_token_is_required_and_said(monkeypatch):
    monkeypatch.delenv("ANIMA_STUDIO_TOKEN", raising=False)
    assert studio_cli.token_for("127.0.0.1") is None and studio_cli.token_for("::1") is None
    token = studio_cli.token_for("0.0.0.0")
    assert len(token) >= 16 and studio_cli.token_for("0.0.0.0") != token
    lines = studio_cli.announcement("0.0.0.0", 8765, token, "/w")
    assert f":8765/?token={token}" in lines[0] and f"http://127.0.0.1:8765/?token={token}" in lines[1]
    assert "needs the token" in lines[2]
    assert studio_cli.announcement("127.0.0.1", 8765, None, "/w") == \
        ["anima studio: http://127.0.0.1:8765/  (workspace /w)"]
    monkeypatch.setenv("ANIMA_STUDIO_TOKEN", "fixed-token-0123456789")  # on loopback too
    assert studio_cli.token_for("127.0.0.1") == "fixed-token-0123456789"
    monkeypatch.setenv("ANIMA_STUDIO_TOKEN", "short")
    with pytest.raises(cli_lib.UsageError, match="ANIMA_STUDIO_TOKEN"):
        studio_cli.token_for("0.0.0.0")


def test_served_hosts_whatever_the_address(monkeypatch):
    monkeypatch.setenv("ANIMA_STUDIO_HOSTS", "studio.lan")
    assert {"127.0.0.1", "localhost", "::1", "studio.lan"} <= set(studio_cli.served_hosts("127.0.0.1"))
    wide = studio_cli.served_hosts("0.0.0.0")
    assert {socket.gethostname().lower(), "localhost", "studio.lan"} <= set(wide)


# -- Host, Origin, frames -------------------------------------------------------------------

def test_foreign_host_refused_beyond_loopback(env):
    _, ws, _ = env
    app = create_app(ws, allowed_hosts=studio_cli.served_hosts("0.0.0.0"), limits=LIMITS)
    client = TestClient(app, base_url="http://192.0.2.1:8765")  # an address: served
    assert client.get("/api").status_code == 200
    assert client.get("/api", headers={"host": f"{socket.gethostname()}:8765"}).status_code == 200
    r = client.get("/api", headers={"host": "rebound.example:8765"})
    assert r.status_code == 403 and "not served here" in r.json()["error"]
    with pytest.raises(WebSocketDisconnect) as exc:
        with client.websocket_connect("/ws/runs/r1/metrics", headers={"host": "rebound.example"}):
            pass
    assert exc.value.code == 1008


@pytest.mark.parametrize("origin, fragment", [
    (None, "must carry an Origin"),
    ("http://evil.example", "cross-origin"),
    ("null", "opaque origin"),
    ("http://testserver:9999", "cross-origin"),
])
def test_foreign_or_missing_origin_changes_nothing(env, origin, fragment):
    _, ws, _ = env
    client = TestClient(create_app(ws, limits=LIMITS))  # no Origin by default
    headers = {} if origin is None else {"origin": origin}
    for method, path in (("PUT", "/api/specs/o.yaml"), ("POST", "/api/presets/velocity-run/copy"),
                         ("POST", "/api/runs"), ("DELETE", "/api/specs/o.yaml")):
        r = client.request(method, path, json=SPEC if method == "PUT" else {"path": "o.yaml"},
                           headers=headers)
        assert r.status_code == 403 and fragment in r.json()["error"], (method, path, r.text)
    assert not (ws / "specs" / "o.yaml").exists()
    assert client.get("/api/labels", headers=headers).status_code == (200 if origin is None else 403)


def test_pages_and_answers_deny_frames(env):
    client, _, _ = env
    for path in ("/", "/index.html", "/api", "/api/nothing", "/api/runs/nope"):
        r = client.get(path)
        assert r.headers["x-frame-options"] == "DENY", path
        assert r.headers["content-security-policy"] == "frame-ancestors 'none'", path
    r = client.get("/api", headers={"origin": "http://evil.example"})
    assert r.status_code == 403 and r.headers["x-frame-options"] == "DENY"


def test_token_required_in_address_cookie_or_header(env):
    _, ws, _ = env
    token = "t0k3n-" * 4
    client = TestClient(create_app(ws, token=token, limits=LIMITS), headers=ORIGIN)
    for headers in ({}, {"authorization": "Bearer wrong"}, {"cookie": "anima_studio_token_80=wrong"}):
        r = client.get("/api", headers=headers)
        assert r.status_code == 403 and "needs its token" in r.json()["error"]
    assert client.get("/api?token=nope").status_code == 403
    with pytest.raises(WebSocketDisconnect) as exc:
        with client.websocket_connect("/ws/runs/r1/metrics"):
            pass
    assert exc.value.code == 1008
    assert client.get("/api", headers={"authorization": f"Bearer {token}"}).status_code == 200
    r = client.get(f"/?token={token}")  # as the printed URL opens the page
    assert r.status_code == 200 and "HttpOnly" in r.headers["set-cookie"]
    assert client.get("/api").status_code == 200  # the cookie carries it now
    assert client.put("/api/specs/tok.yaml", json=SPEC).status_code == 201
    with client.websocket_connect("/ws/runs/r1/metrics") as sock:
        assert _until(sock, "status")["status"] == "stopped"
    (ws / "specs" / "tok.yaml").unlink()


# -- paths and links ------------------------------------------------------------------------

BAD_NAMES = ["%2e%2e", "..%2F..%2Foutside", "%2Fetc%2Fpasswd", "x%00", "..%5C..%5Cx", ".hidden",
             "%2e%2e%2foutside%2fsecret.yaml"]
NAME_ROUTES = [("GET", "/api/runs/{}"), ("GET", "/api/runs/{}/metrics"),
               ("POST", "/api/runs/{}/stop"), ("GET", "/api/play/{}/geoms"),
               ("GET", "/api/poses/{}"), ("PUT", "/api/poses/{}"), ("GET", "/api/presets/{}"),
               ("POST", "/api/presets/{}/copy")]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_traversal_refused_on_every_named_route(env, name):
    client, ws, outside = env
    before = _snapshot(outside), _snapshot(ws / "specs")
    for method, route in NAME_ROUTES:
        r = client.request(method, route.format(name), json={} if method != "GET" else None)
        assert r.status_code in (400, 404, 405), (method, route, name, r.status_code)
        assert "error" in r.json() and "leaked" not in r.text
    for route in ("/ws/play/{}", "/ws/runs/{}/metrics"):
        try:
            with client.websocket_connect(route.format(name)) as sock:
                assert sock.receive_json()["type"] == "error", route
        except WebSocketDisconnect:  # a path no route matches: closed before it is accepted
            pass
    assert (_snapshot(outside), _snapshot(ws / "specs")) == before


@pytest.mark.parametrize("field, value", [
    ("name", "../x"), ("name", "/abs"), ("name", "a\x00"), ("name", ".."),
    ("spec", "../../outside/secret.yaml"), ("spec", "/etc/passwd.yaml"), ("spec", "x\x00.yaml"),
    ("spec", "%2e%2e/x.yaml"),
])
def test_traversal_refused_in_bodies_and_queries(env, field, value):
    client, ws, outside = env
    body = {"name": "fine", "spec": "fine.yaml", field: value}
    r = client.post("/api/runs", json=body)
    assert r.status_code in (400, 404) and "error" in r.json(), (field, value, r.text)
    assert not (ws / "runs" / "fine").exists()
    r = client.get("/api/character", params={"name": value if field == "spec" else f"{value}.yaml"})
    assert r.status_code in (400, 404) and "error" in r.json()
    r = client.post("/api/check", params={"path": value}, json=SPEC)
    assert r.status_code in (400, 404) and "error" in r.json()


def _copy_run(ws: Path, name: str) -> Path:
    d = ws / "runs" / name
    shutil.copytree(ws / "runs" / "r1", d)
    return d


@pytest.mark.parametrize("entry", ["metrics.jsonl", "spec.yaml", "checkpoints", "deep/nested"])
def test_links_out_of_a_run_directory_refused(env, entry):
    client, ws, outside = env
    name = f"leak-{entry.replace('/', '-').replace('.', '-')}"
    d = _copy_run(ws, name)
    target = {"metrics.jsonl": outside / "secret.jsonl", "spec.yaml": outside / "secret.yaml"}
    link = d / entry
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.exists():
        shutil.rmtree(link) if link.is_dir() else link.unlink()
    link.symlink_to(target.get(entry, outside), target_is_directory=entry not in target)
    before = _snapshot(outside)
    try:
        for method, path in (("GET", f"/api/runs/{name}"), ("GET", f"/api/runs/{name}/metrics"),
                             ("GET", f"/api/play/{name}/geoms")):
            r = client.request(method, path)
            assert r.status_code == 400 and "leads outside the workspace" in r.json()["error"], path
        r = client.post("/api/runs", json={"name": name, "resume": True})
        assert r.status_code == 400 and "leads outside" in r.json()["error"]
        for route in (f"/ws/play/{name}", f"/ws/runs/{name}/metrics"):
            with client.websocket_connect(route) as sock:
                assert "leads outside" in sock.receive_json()["error"], route
        listed = client.get("/api/runs")
        assert name not in [r["name"] for r in listed.json()] and "leaked" not in listed.text
    finally:
        shutil.rmtree(d)
    assert _snapshot(outside) == before


def test_a_log_linked_out_is_refused(env):
    client, ws, outside = env
    d = _copy_run(ws, "logged")
    logs = ws / "runs" / runs_lib.LOGS
    logs.mkdir(exist_ok=True)
    (logs / "logged.log").symlink_to(outside / "secret.jsonl")
    try:
        r = client.get("/api/runs/logged")
        assert r.status_code == 400 and "leaked" not in r.text
        r = client.post("/api/runs", json={"name": "logged", "resume": True})
        assert r.status_code == 400 and "leaked" not in r.text
    finally:
        (logs / "logged.log").unlink()
        shutil.rmtree(d)
    assert (outside / "secret.jsonl").read_text().count("\n") == 1


@pytest.mark.parametrize("plugin", ["../../../outside/evil.py", "os", "/abs/evil.py"])
def test_plugins_only_from_inside_the_workspace(env, plugin):
    """A run whose spec names a plugin outside the workspace (or a module) is neither
    played, drawn nor resumed, and the plugin is never imported."""
    client, ws, outside = env
    d = _copy_run(ws, "plugged")
    spec = d / "spec.yaml"
    spec.write_text(spec.read_text() + f"plugins: [{json.dumps(plugin)}]\n")
    try:
        assert client.get("/api/play/plugged/geoms").json()["path"] == "plugins[0]"
        with client.websocket_connect("/ws/play/plugged") as sock:
            assert "plugins[0]" in sock.receive_json()["error"]
        r = client.post("/api/runs", json={"name": "plugged", "resume": True})
        assert r.status_code == 422 and r.json()["path"] == "plugins[0]"
    finally:
        shutil.rmtree(d)
    assert not (outside / "ran").exists()


def test_trainer_imports_nothing_from_the_workspace(env):
    """The trainer's interpreter runs with -P in its run directory: a numpy.py in the
    workspace, in runs/ or in the run directory shadows nothing."""
    _, ws, _ = env
    d = ws / "runs" / "shadow"
    d.mkdir()
    marker = ws.parent / "shadowed"
    for folder in (ws, ws / "runs", d):
        (folder / "numpy.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    runs = runs_lib.Runs(ws / "runs")
    try:
        assert runs_lib.trainer_command(Path("s.yaml"), d, None, False)[:2] == list(runs_lib.PYTHON)
        cmd = [*runs_lib.PYTHON, "-c", "import numpy, os; print('numpy', numpy.__file__); "
                                       "print('cwd', os.getcwd())"]
        assert runs._spawn("shadow", cmd, d).wait(60) == 0
        log = runs.log_tail("shadow")
        assert "site-packages" in log and f"cwd {ws}\n" not in log and not marker.exists(), log
    finally:
        for folder in (ws, ws / "runs"):
            (folder / "numpy.py").unlink()
        shutil.rmtree(d)


# -- sizes and shapes -----------------------------------------------------------------------

def _asgi_post(app, receive_chunks, headers=()):
    """POST /api/check to ``app`` as a server would; (status, body, chunks read)."""
    sent, read = [], 0

    async def receive():
        nonlocal read
        read += 1
        return next(receive_chunks)

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "method": "POST", "path": "/api/check", "raw_path": b"/api/check",
             "query_string": b"", "headers": [(b"host", b"testserver"),
                                              (b"origin", b"http://testserver"), *headers],
             "scheme": "http", "server": ("testserver", 80), "client": ("127.0.0.1", 1),
             "http_version": "1.1", "root_path": "", "asgi": {"version": "3.0"}}
    # A thread of its own: a browser test earlier in the session may hold this thread's loop.
    with ThreadPoolExecutor(max_workers=1) as pool:
        pool.submit(asyncio.run, app(scope, receive, send)).result()
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    return sent[0]["status"], json.loads(body), read


def test_declared_oversized_body_refused_before_reading(env):
    _, ws, _ = env

    def never():
        raise AssertionError("the body was read")
        yield

    status, body, read = _asgi_post(create_app(ws, limits=LIMITS), never(),
                                    [(b"content-length", str(MAX_BODY + 1).encode())])
    assert status == 413 and "too large" in body["error"] and read == 0


def test_streamed_body_stops_at_the_limit(env):
    """A body without Content-Length that never ends: reading stops just past the limit."""
    _, ws, _ = env
    chunk = b" " * 65536

    def endless():
        while True:
            yield {"type": "http.request", "body": chunk, "more_body": True}

    status, body, read = _asgi_post(create_app(ws, limits=LIMITS), endless())
    assert status == 413 and "too large" in body["error"]
    assert read == MAX_BODY // len(chunk) + 1


MALFORMED = [
    ("[" * 3000 + "]" * 3000, "application/json", "nested more than 32 levels"),
    ("[" * 40 + "]" * 40, "application/json", "nested more than 32 levels"),
    ('{"character": ', "application/json", "not valid JSON"),
    ('{"a": "\x00"}', "application/json", "NUL"),
    ("a: &a [1, 2]\n" + "".join(f"{k}: &{k} [{', '.join(['*' + p] * 10)}]\n"
                                for p, k in zip("abcdef", "bcdefg")),
     "application/yaml", "too big"),
]


@pytest.mark.parametrize("text, kind, fragment", MALFORMED, ids=["3000-deep", "40-deep", "cut",
                                                                  "nul", "yaml-aliases"])
def test_malformed_bodies_are_json_400(env, text, kind, fragment):
    client, _, _ = env
    r = client.post("/api/check", content=text.encode(), headers={"content-type": kind})
    assert r.status_code == 400 and fragment in r.json()["error"], r.text
    assert client.put("/api/specs/m.yaml", content=text.encode(),
                      headers={"content-type": kind}).status_code == 400
    assert client.get("/api").status_code == 200


def test_deep_yaml_body_is_a_json_error(env):
    client, _, _ = env
    r = client.post("/api/check", content=("a: " + "[" * 3000 + "]" * 3000).encode(),
                    headers={"content-type": "application/yaml"})
    assert r.status_code in (400, 422) and "nested too deeply" in r.json()["error"], r.text


def test_bad_bytes_body_is_json_400(env):
    client, _, _ = env
    r = client.post("/api/check", content=b"\xff\xfe{}", headers={"content-type": "application/json"})
    assert r.status_code == 400 and "UTF-8" in r.json()["error"]


# -- a real server: protocol-level limits and the connection kept ----------------------------

@pytest.fixture(scope="module")
def served(env):
    """The studio served by uvicorn as ``anima studio`` serves it, in a thread."""
    _, ws, _ = env
    sock = studio_cli.listen("127.0.0.1", 0)
    app = create_app(ws, allowed_hosts=studio_cli.served_hosts("127.0.0.1"), limits=LIMITS)
    server = studio_cli.make_server(app, LIMITS)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive()
        time.sleep(0.05)
    yield sock.getsockname()[1]
    server.should_exit = True
    thread.join(30)


def test_connection_stays_usable_after_a_malformed_body(served):
    conn = http.client.HTTPConnection("127.0.0.1", served, timeout=30)
    origin = {"Origin": f"http://127.0.0.1:{served}", "Content-Type": "application/json"}
    conn.request("POST", "/api/check", body="[" * 3000 + "]" * 3000, headers=origin)
    first = conn.sock
    r = conn.getresponse()
    assert r.status == 400 and "nested" in json.loads(r.read())["error"]
    conn.request("GET", "/api")
    r = conn.getresponse()
    assert r.status == 200 and json.loads(r.read())["routes"] and conn.sock is first
    conn.close()


def test_chunked_body_over_the_limit_is_413(served):
    conn = http.client.HTTPConnection("127.0.0.1", served, timeout=30)
    chunks = (b" " * 65536 for _ in range(MAX_BODY // 65536 + 1))
    conn.request("POST", "/api/check", body=chunks, encode_chunked=True,
                 headers={"Origin": f"http://127.0.0.1:{served}", "Content-Type": "application/json"})
    r = conn.getresponse()
    assert r.status == 413 and "too large" in json.loads(r.read())["error"]
    conn.close()


def test_oversized_frame_refused_by_the_protocol(served):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    url = f"ws://127.0.0.1:{served}/ws/runs/r1/metrics"
    with connect(url, origin=f"http://127.0.0.1:{served}", max_size=None) as sock:
        sock.send("x" * (LIMITS.message_bytes + 1))
        with pytest.raises(ConnectionClosed) as exc:
            while True:
                sock.recv(timeout=30)
    assert exc.value.rcvd is not None and exc.value.rcvd.code == 1009
    with connect(url, origin=f"http://127.0.0.1:{served}") as sock:  # the next one is served
        assert json.loads(sock.recv(timeout=30))["type"] == "status"


# -- floods -------------------------------------------------------------------------------

def _until(sock, kind):
    for _ in range(400):
        m = sock.receive_json()
        if m["type"] == kind:
            return m
    raise AssertionError(f"no {kind} message")


def _refused_for_room(client, path):
    with client.websocket_connect(path) as sock:
        m = sock.receive_json()
        assert m["type"] == "error" and m["status"] == 429 and "too many" in m["error"], m
        with pytest.raises(WebSocketDisconnect) as exc:
            sock.receive_json()
    assert exc.value.code == 1013


def test_metrics_sockets_only_for_runs_that_exist_and_capped(env):
    client, _, _ = env
    with client.websocket_connect("/ws/runs/nope/metrics") as sock:
        assert "no run 'nope'" in sock.receive_json()["error"]
        with pytest.raises(WebSocketDisconnect) as exc:
            sock.receive_json()
    assert exc.value.code == 1008
    with contextlib.ExitStack() as stack:
        socks = [stack.enter_context(client.websocket_connect("/ws/runs/r1/metrics"))
                 for _ in range(LIMITS.metrics_sockets)]
        for s in socks:
            _until(s, "status")
        _refused_for_room(client, "/ws/runs/r1/metrics")
        assert _timed_api(client) < RESPONSIVE_S
        socks[0].send_text("hello")  # this socket takes no messages: an error, still open
        assert "takes no messages" in _until(socks[0], "error")["error"]
    with client.websocket_connect("/ws/runs/r1/metrics") as sock:  # room again
        _until(sock, "status")


def test_play_socket_flood_refused_and_api_responsive(env):
    client, _, _ = env
    with contextlib.ExitStack() as stack:
        for _ in range(LIMITS.play_sessions):
            sock = stack.enter_context(client.websocket_connect("/ws/play/r1"))
            assert sock.receive_json()["type"] == "hello"
            assert _timed_api(client) < RESPONSIVE_S
        for _ in range(5):
            _refused_for_room(client, "/ws/play/r1")
            assert _timed_api(client) < RESPONSIVE_S
    with client.websocket_connect("/ws/play/r1") as sock:  # room again
        assert sock.receive_json()["type"] == "hello"


def test_push_flood_answered_and_api_responsive(env):
    client, _, _ = env
    n = 300
    with client.websocket_connect("/ws/play/r1") as sock:
        assert sock.receive_json()["type"] == "hello"
        for _ in range(n):
            sock.send_json({"type": "push", "force": [100.0, 0.0, 0.0]})
        assert _timed_api(client) < RESPONSIVE_S
        answers = {"ack": 0, "error": 0}
        while sum(answers.values()) < n:
            m = sock.receive_json()
            if m["type"] == "error":
                assert "too many commands waiting" in m["error"], m
            if m["type"] in answers:
                answers[m["type"]] += 1
        assert answers["ack"] >= 1
        assert _timed_api(client) < RESPONSIVE_S
        for _ in range(2):  # the second frame comes from a step begun after the last
            _until(sock, "frame")  # command was queued: that step applied the queue
        sock.send_json({"type": "pause"})
        assert _until(sock, "ack")["of"] == "pause"
        # the ack says the pause is queued: a step begun before it still sends its
        # frame unpaused, and the step after it applies the pause
        _until(sock, "frame")
        assert _until(sock, "frame")["paused"] is True


def test_malformed_messages_are_error_frames(env):
    client, _, _ = env
    with client.websocket_connect("/ws/play/r1") as sock:
        assert sock.receive_json()["type"] == "hello"
        for text, fragment in (("[" * 3000 + "]" * 3000, "nested more than 32 levels"),
                               ('{"type": "set", "label": ' + "[" * 40 + "]" * 40 + "}",
                                "nested more than 32 levels"),
                               ("x" * (LIMITS.message_bytes + 1), "too large"),
                               ("{", "not valid JSON")):
            sock.send_text(text)
            assert fragment in _until(sock, "error")["error"]
        sock.send_json({"type": "reset"})
        assert _until(sock, "ack")["of"] == "reset"


# -- trainers: how many, and stopping them ------------------------------------------------

@pytest.fixture
def fake_trainer(tmp_path, monkeypatch):
    script = tmp_path / "fake_trainer.py"
    script.write_text(FAKE_TRAINER)
    monkeypatch.setattr(runs_lib, "trainer_command",
                        lambda spec, run_dir, steps, resume: [sys.executable, str(script), str(run_dir)])


def _wait_for(path: Path, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < deadline, f"no {path}"
        time.sleep(0.05)


def test_trainers_capped_and_stop_is_idempotent(env, fake_trainer):
    client, ws, _ = env
    start = {"preset": "velocity-run", "steps": 64}
    r = client.post("/api/runs", json={**start, "name": "s1"})
    assert r.status_code == 202, r.text
    run = ws / "runs" / "s1"
    _wait_for(run / "started")
    assert int((run / "started").read_text()) != os.getsid(0)  # a session of its own
    r = client.post("/api/runs", json={**start, "name": "s2"})
    assert r.status_code == 429 and "as many as this studio runs at once" in r.json()["error"]
    assert not (ws / "runs" / "s2").exists()
    for _ in range(3):  # Stop, and Stop again while it checkpoints
        r = client.post("/api/runs/s1/stop")
        assert r.status_code == 202 and r.json()["status"] == "stopping"
        assert client.get("/api/runs/s1").json()["stopping"] is True
    deadline = time.monotonic() + 30
    while client.get("/api/runs/s1").json()["status"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.1)
    info = client.get("/api/runs/s1").json()
    assert info["returncode"] == 130 and info["has_checkpoint"]
    assert (run / "signals").read_text() == f"{int(signal.SIGINT)}\n"
    assert client.post("/api/runs/s1/stop").status_code == 409
    shutil.rmtree(run)


STUDIO = """\
import sys
from anima.studio import runs
runs.trainer_command = lambda spec, run_dir, steps, resume: [sys.executable, {script!r}, str(run_dir)]
from anima.cli import main
sys.exit(main(["studio", "--host", "0.0.0.0", "--port", "0", "--workspace", {ws!r}]))
"""


def _call(port, method, path, body=None, **headers):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    conn.request(method, path, body=None if body is None else json.dumps(body), headers=headers)
    r = conn.getresponse()
    raw = r.read()
    out = r.status, json.loads(raw) if "json" in r.headers["content-type"] else raw, r.headers
    conn.close()
    return out


def _ignore_sigint():
    """As a shell starts a background job (``anima studio &`` in a script)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.slow
@pytest.mark.parametrize("sigint_ignored", [False, True], ids=["foreground", "background"])
def test_served_beyond_loopback_token_and_ctrl_c_checkpoints(tmp_path, monkeypatch,
                                                             sigint_ignored):
    """``anima studio --host 0.0.0.0``: the URL carries a token and nothing is served
    without it; Ctrl-C in its terminal (SIGINT to its process group) reaches its trainer
    once, through the studio, and the trainer checkpoints before the studio exits as
    interrupted (130), also when it was started with SIGINT ignored."""
    monkeypatch.delenv("ANIMA_STUDIO_TOKEN", raising=False)
    script = tmp_path / "fake_trainer.py"
    script.write_text(FAKE_TRAINER)
    ws = tmp_path / "w"
    proc = subprocess.Popen([sys.executable, "-c", STUDIO.format(script=str(script), ws=str(ws))],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True,  # its own group: as a terminal's job
                            preexec_fn=_ignore_sigint if sigint_ignored else None)
    try:
        first = proc.stdout.readline()
        found = re.search(r"http://[^/\s]+:(\d+)/\?token=(\S+)", first)
        assert found, first
        port, token = int(found[1]), found[2]
        assert "needs the token" in proc.stdout.readline() + proc.stdout.readline()
        auth = {"Authorization": f"Bearer {token}", "Origin": f"http://127.0.0.1:{port}"}
        assert _call(port, "GET", "/api")[0] == 403
        status, _, headers = _call(port, "GET", f"/?token={token}")
        assert status == 200 and headers["x-frame-options"] == "DENY"
        assert _call(port, "GET", "/api", Host="rebound.example", **auth)[0] == 403
        status, out, _ = _call(port, "POST", "/api/runs", {"preset": "velocity-run", "name": "c"},
                               **auth)
        assert status == 202, out
        _wait_for(ws / "runs" / "c" / "started", 60)
        os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C
        assert proc.wait(60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    run = ws / "runs" / "c"
    assert (run / "checkpoints" / "1.ckpt").is_file()
    assert (run / "signals").read_text() == f"{int(signal.SIGINT)}\n"
