"""The studio's limits set from the command line (``anima studio --max-*``) and its spec
checks off the event loop (docs/reliability.md, "The studio")."""

import contextlib
import json
import re
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

pytest.importorskip("starlette")
from starlette.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402

from anima import cli as cli_lib  # noqa: E402
from anima import studio as studio_cli  # noqa: E402
from anima.studio import create_app, play as play_lib, runs as runs_lib  # noqa: E402
from anima.studio import workspace as workspace_lib  # noqa: E402
from anima.studio.limits import KIB, Limits, cores  # noqa: E402

ORIGIN = {"origin": "http://testserver"}
SPEC = {"character": "walker",
        "rewards": [{"label": "HeadHeightRelFeet", "objective": "maximize", "tol_min": 0.0,
                     "tol_max": 1.5, "priority": 0.4}]}
PLAYED = "biped"  # a trained preset: every new workspace gets a copy in runs/
BAD_VALUES = [
    ("--max-trainers", "0", "argument --max-trainers: must be in [1, 1,024] (got 0)"),
    ("--max-play-sessions", "5000", "argument --max-play-sessions: must be in [1, 1,024] "
                                    "(got 5,000)"),
    ("--max-body-kb", "lots", "argument --max-body-kb: must be a whole number (got 'lots')"),
    ("--max-message-kb", "-1", "argument --max-message-kb: must be in [1, 1,024] (got -1)"),
]


def _limits(*argv) -> Limits:
    """The limits ``anima studio ARGV`` serves with."""
    return studio_cli.limits_of(cli_lib.build_parser().parse_args(["studio", *argv]))


# -- the options ------------------------------------------------------------------------

def test_the_options_set_the_limits_and_default_to_them():
    assert _limits() == Limits() and _limits().trainers == cores()
    assert _limits("--max-trainers", "3", "--max-play-sessions", "5", "--max-body-kb", "2",
                   "--max-message-kb", "4") == Limits(trainers=3, play_sessions=5,
                                                      body_bytes=2 * KIB, message_bytes=4 * KIB)


@pytest.mark.parametrize("flag, value, rule", BAD_VALUES, ids=[b[0] for b in BAD_VALUES])
def test_a_limit_out_of_range_is_one_line(capsys, tmp_path, flag, value, rule):
    ws = tmp_path / "ws"
    assert cli_lib.main(["studio", "--workspace", str(ws), "--port", "0", flag, value]) == 2
    assert capsys.readouterr().err == f"error: anima studio: {rule}\n"
    assert not ws.exists()


@pytest.mark.slow
def test_a_limit_out_of_range_is_one_line_from_the_command(tmp_path):
    for flag, value, rule in BAD_VALUES:
        res = subprocess.run([sys.executable, "-m", "anima.cli", "studio", "--port", "0",
                              "--workspace", str(tmp_path / "ws"), flag, value],
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 2 and res.stdout == "", res
        assert res.stderr == f"error: anima studio: {rule}\n", res.stderr


# -- what they change ---------------------------------------------------------------------

def test_max_trainers_caps_the_trainings(tmp_path, monkeypatch):
    monkeypatch.setattr(runs_lib, "trainer_command", lambda spec, run_dir, steps, resume:
                        [sys.executable, "-c", "import time; time.sleep(60)"])
    start = {"preset": "velocity-run", "steps": 64}
    with TestClient(create_app(tmp_path / "ws", limits=_limits("--max-trainers", "1")),
                    headers=ORIGIN) as client:
        assert client.post("/api/runs", json={**start, "name": "a"}).status_code == 202
        r = client.post("/api/runs", json={**start, "name": "b"})
        assert r.status_code == 429, r.text
        assert r.json()["error"].startswith("1 training(s) are running, as many as this studio "
                                            "runs at once: stop one first")
        assert not (tmp_path / "ws" / "runs" / "b").exists()
        assert client.post("/api/runs/a/stop").status_code == 202


def test_max_body_kb_refuses_a_larger_body(tmp_path):
    with TestClient(create_app(tmp_path / "ws", limits=_limits("--max-body-kb", "1")),
                    headers=ORIGIN) as client:
        r = client.post("/api/check", content=json.dumps({**SPEC, "pad": " " * KIB}))
        assert r.status_code == 413 and r.json()["error"] == ("request body too large "
                                                              "(at most 1024 bytes)")
        assert client.post("/api/check", json=SPEC).status_code == 200


def test_a_play_command_is_held_to_the_message_limit_given():
    command = json.dumps({"type": "pause"}) + " " * (100 * KIB)
    with pytest.raises(play_lib.BadMessage, match=r"too large: \d+ bytes \(at most 65536\)"):
        play_lib.parse_message(command)
    assert play_lib.parse_message(command, _limits("--max-message-kb", "128").message_bytes
                                  ).type == "pause"


@pytest.mark.slow
def test_max_play_sessions_and_max_message_kb_hold_on_the_play_socket(tmp_path):
    """One play socket at most; a 100 KiB command (over the default 64) is taken.
    (Slow: a play session loads its policy and builds its simulation, 10 s and more
    on a busy machine.)"""
    limits = _limits("--max-play-sessions", "1", "--max-message-kb", "128")
    with TestClient(create_app(tmp_path / "ws", limits=limits), headers=ORIGIN) as client:
        with client.websocket_connect(f"/ws/play/{PLAYED}") as sock:
            assert sock.receive_json()["type"] == "hello"
            sock.send_text(json.dumps({"type": "pause"}) + " " * (100 * KIB))
            while (m := sock.receive_json())["type"] == "frame":
                pass
            assert m == {"type": "ack", "of": "pause"}
            with client.websocket_connect(f"/ws/play/{PLAYED}") as second:
                refused = second.receive_json()
                assert refused["status"] == 429 and "at most 1" in refused["error"], refused
                with pytest.raises(WebSocketDisconnect):
                    second.receive_json()


@pytest.mark.slow
def test_anima_studio_serves_within_the_limits_it_is_given(tmp_path):
    """A real ``anima studio --max-body-kb 1 --max-message-kb 1``: a 2 KiB body is a
    413, a 2 KiB WebSocket message closes the socket (1009, uvicorn's protocol layer)."""
    import http.client

    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    proc = subprocess.Popen([sys.executable, "-m", "anima.cli", "studio", "--port", "0",
                             "--workspace", str(tmp_path / "ws"), "--max-body-kb", "1",
                             "--max-message-kb", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", proc.stdout.readline())[1])
        origin = f"http://127.0.0.1:{port}"
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        conn.request("POST", "/api/check", body=json.dumps({**SPEC, "pad": " " * 2 * KIB}),
                     headers={"Origin": origin, "Content-Type": "application/json"})
        r = conn.getresponse()
        assert r.status == 413 and "at most 1024 bytes" in json.loads(r.read())["error"]
        conn.close()
        with connect(f"ws://127.0.0.1:{port}/ws/runs/{PLAYED}/metrics", origin=origin,
                     max_size=None) as sock:
            sock.send("x" * 2 * KIB)
            with pytest.raises(ConnectionClosed) as closed:
                while True:
                    sock.recv(timeout=60)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009
    finally:
        proc.terminate()
        proc.wait(60)


# -- spec checks off the event loop ---------------------------------------------------------

SLOW_CHECK_S = 2.0


def test_a_slow_check_leaves_the_server_responsive(tmp_path, monkeypatch):
    """While a spec takes seconds to validate, other requests are answered at once."""
    validating = threading.Event()
    validate = workspace_lib.Workspace.validate

    def slow_validate(self, data, base_dir=None):
        validating.set()
        time.sleep(SLOW_CHECK_S)
        return validate(self, data, base_dir)

    monkeypatch.setattr(workspace_lib.Workspace, "validate", slow_validate)
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(TestClient(create_app(tmp_path / "ws"), headers=ORIGIN))
        pool = stack.enter_context(ThreadPoolExecutor(max_workers=1))
        checking = pool.submit(client.post, "/api/check", json=SPEC)
        assert validating.wait(60)
        t = time.monotonic()
        assert client.get("/api").status_code == 200
        assert time.monotonic() - t < SLOW_CHECK_S / 2
        assert not checking.done()  # answered while the check ran
        r = checking.result(60)
        assert r.status_code == 200 and r.json()["rewards"], r.text
