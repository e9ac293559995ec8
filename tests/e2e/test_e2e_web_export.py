"""`anima export RUN --web OUT` in a real Chromium: the exported folder, served by a plain
static file server (Python's http.server, as any static host would), runs the trained
character in the page (MuJoCo's WebAssembly build, the policy in ONNX Runtime Web) and the
studio's Play controls steer it.

- parity: velocity-run in the page (``?manual=1``, stepped by ``window.__anima.step``)
  against tests/_web_reference.py's Python play of the same run, from the same state with
  the same held target: observations and actions agree at every control step of the first
  second (OBS_ATOL, ACTION_ATOL), and the drift of qpos over 5 s is reported and bounded;
- steering: velocity-run's CoMVelX slider at 2 m/s (the speed shown reaches it), squat's
  pelvis height slider, hands' hand target (the shown hand position moves toward it);
- the folder: self-contained (every request the page makes stays on its server), under
  20 MB.

docs/web-export.md states the numbers these tests measure.
"""

from __future__ import annotations

import functools
import http.server
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import REPO, set_slider  # tests/e2e/conftest.py

pytest.importorskip("playwright")

STATIC_EXPORT = REPO / "anima" / "studio" / "static_export" / "index.html"
PRESETS = REPO / "presets"
MAX_BYTES = 20 * 1024 * 1024  # the folder of a shipped preset
LOAD_MS = 120_000             # fetch, inflate and compile both runtimes on a busy machine

# parity (velocity-run, CoMVelX held at PARITY_SPEED from the manifest's init)
PARITY_SPEED = 2.0
PARITY_STEPS = 40             # the first second at ctrl_dt 0.025: obs and actions compared
DRIFT_S = 5.0                 # the trajectory compared over this long: its drift reported
# Two float32 graphs (ONNX Runtime Web here, JAX in Python) over two MuJoCo builds (3.14.0,
# 4.0.1): their outputs differ in the 7th digit, and a running gait amplifies that about
# tenfold per 0.4 s, as it does a 1e-6 change of the initial state in Python alone. So:
OBS_ATOL = 1e-2               # measured 3.4e-3 over the first second (velocities up to ~10)
ACTION_ATOL = 2e-3            # measured 3.4e-4
QPOS_ATOL_1S = 1e-3           # measured 1.1e-4
DRIFT_MAX = 1.5               # max |qpos diff| over 5 s (m or rad): measured 0.72, as the same
                              # 1e-6 change in Python gives (0.7 to 1.0): the same gait, its phase drifted
TRAVEL_ATOL = 0.5             # m: the distance run in 5 s (about 9 m)


# -- the exported folders and a static server over them ------------------------------------

@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A static file server over a folder of exported runs: site.url(name) is a run's page,
    site.export(name) exports presets/NAME there once (`anima export ... --web`)."""
    if not STATIC_EXPORT.is_file():
        pytest.fail("the exported page is not built (anima/studio/static_export/index.html is "
                    "missing): run `make web`", pytrace=False)
    root = tmp_path_factory.mktemp("web")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(root)))
    threading.Thread(target=server.serve_forever, daemon=True).start()

    class Site:
        origin = f"http://127.0.0.1:{server.server_address[1]}"

        def export(self, name: str) -> Path:
            out = root / name
            if not (out / "anima-web.json").is_file():
                r = subprocess.run([sys.executable, "-m", "anima.cli", "export", str(PRESETS / name),
                                    "--web", str(out)], cwd=REPO, capture_output=True, text=True,
                                   env={**os.environ, "JAX_PLATFORMS": "cpu"}, timeout=600)
                assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
            return out

        def url(self, name: str, query: str = "") -> str:
            self.export(name)
            return f"{self.origin}/{name}/{query}"

    yield Site()
    server.shutdown()


@pytest.fixture
def web(browser):
    """A fresh page; ``web.errors`` collects console errors and uncaught exceptions,
    ``web.requests`` every URL the page asked for."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(30_000)
    page = context.new_page()
    page.errors, page.requests = [], []
    page.on("console", lambda m: m.type == "error" and page.errors.append(m.text))
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    context.on("request", lambda r: page.requests.append(r.url))
    yield page
    context.close()


def open_page(page, url: str) -> dict:
    """Load an exported page and wait until it runs; its manifest."""
    page.goto(url)
    page.wait_for_function("window.__anima && (window.__anima.isReady || window.__anima.error !== null)",
                           timeout=LOAD_MS)
    error = page.evaluate("window.__anima.error")
    assert error is None, f"the page did not start: {error}\n{page.errors}"
    return page.evaluate("window.__anima.manifest")


def frames_since(page, step: int) -> list[dict]:
    return page.evaluate("(s) => window.__anima_play.since(s)", step)


def simulate(page, seconds: float, timeout_s: float = 120.0) -> list[dict]:
    """Wait until ``seconds`` of simulated time have passed (a slow machine runs the page
    slower than real time: simulated seconds, not wall seconds); the frames of that time."""
    dt = page.evaluate("window.__anima.manifest.ctrl_dt")
    step0 = page.evaluate("window.__anima_play.lastFrame.step")
    page.wait_for_function("([s, n]) => window.__anima_play.lastFrame.step >= s + n",
                           arg=[step0, round(seconds / dt)], timeout=timeout_s * 1000)
    return frames_since(page, step0)


def shown(page, testid: str) -> float:
    text = page.text_content(f"[data-testid='{testid}']")
    assert text not in (None, "", "–"), f"{testid} shows {text!r}"
    return float(text)


# -- parity with Python -------------------------------------------------------------------------

def test_observations_and_actions_match_python_and_the_trajectory_stays_close(site, web):
    from _web_reference import reference  # tests/_web_reference.py

    manifest = open_page(web, site.url("velocity-run", "?manual=1"))
    n = round(DRIFT_S / manifest["ctrl_dt"])
    holds = {"CoMVelX": PARITY_SPEED}
    init = manifest["init"]
    web.evaluate("([l, v]) => window.__anima.hold(l, v)", ["CoMVelX", PARITY_SPEED])
    web.evaluate("([q, v]) => window.__anima.setState(q, v)", [init["qpos"], init["qvel"]])
    page_steps = web.evaluate("(n) => window.__anima.step(n)", n)
    assert len(page_steps) == n, f"the page stepped {len(page_steps)} of {n} control steps"
    ref = reference(PRESETS / "velocity-run", DRIFT_S, holds)
    py = _steps(ref)
    assert len(py) >= n, (len(py), n)

    obs_diff = [max(abs(a - b) for a, b in zip(p["obs"], q["obs"])) for p, q in zip(page_steps, py)]
    act_diff = [max(abs(a - b) for a, b in zip(p["actions"], q["actions"])) for p, q in zip(page_steps, py)]
    qpos_diff = [max(abs(a - b) for a, b in zip(p["qpos"], q["qpos"])) for p, q in zip(page_steps, py)]
    first = slice(0, PARITY_STEPS)
    travel = [steps[-1]["qpos"][0] - steps[0]["qpos"][0] for steps in (page_steps, py[:n])]
    print(f"\nparity, velocity-run, CoMVelX held at {PARITY_SPEED}: first {PARITY_STEPS} steps: "
          f"max |obs diff| {max(obs_diff[first]):.2e}, max |action diff| {max(act_diff[first]):.2e}, "
          f"max |qpos diff| {max(qpos_diff[first]):.2e}; over {DRIFT_S:g} s: max |qpos diff| "
          f"{max(qpos_diff):.2e} (at step {qpos_diff.index(max(qpos_diff))}), run {travel[0]:.2f} m "
          f"in the page, {travel[1]:.2f} m in Python")
    for k in range(PARITY_STEPS):
        assert obs_diff[k] <= OBS_ATOL, f"step {k}: |obs diff| {obs_diff[k]:.2e} > {OBS_ATOL}"
        assert act_diff[k] <= ACTION_ATOL, f"step {k}: |action diff| {act_diff[k]:.2e} > {ACTION_ATOL}"
        assert qpos_diff[k] <= QPOS_ATOL_1S, f"step {k}: |qpos diff| {qpos_diff[k]:.2e} > {QPOS_ATOL_1S}"
    assert max(qpos_diff) <= DRIFT_MAX, f"qpos drifted {max(qpos_diff):.3f} > {DRIFT_MAX} in {DRIFT_S} s"
    assert abs(travel[0] - travel[1]) <= TRAVEL_ATOL, travel
    assert not web.errors, web.errors


def _steps(ref: dict) -> list[dict]:
    """tests/_web_reference.py's arrays ([K, ...] each) as one {obs, actions, qpos} per
    control step, as the page's step(n) gives them."""
    keys = ("obs", "actions", "qpos")
    return [{k: [float(x) for x in ref[k][i]] for k in keys} for i in range(len(ref["obs"]))]


# -- steering ---------------------------------------------------------------------------------

def test_velocity_run_follows_its_speed_slider(site, web):
    open_page(web, site.url("velocity-run"))
    set_slider(web, "CoMVelX", 2.0)
    web.wait_for_function("window.__anima_play.lastFrame.held.includes('CoMVelX')", timeout=10_000)
    # The run starts again with the target at 2 m/s (held targets stay held across a reset).
    # The policy was trained on a sweep, a target that changes at most 0.6 m/s per second: a
    # jump from the default 0.55 to 2.0 in mid-run makes it fall in Python too, after 53 of
    # 64 switch times spread over the first 4.7 s (docs/web-export.md), so where the page's
    # clock happens to deliver the slider would decide the falls.
    reset_at = web.evaluate("window.__anima_play.lastFrame.step")
    web.click("[data-testid=play-reset]")
    web.wait_for_function("(s) => window.__anima_play.since(s).some((f) => f.t < 0.1)", arg=reset_at,
                          timeout=30_000)
    frames = simulate(web, 5.0)
    assert all(abs(f["targets"]["CoMVelX"] - 2.0) < 1e-4 for f in frames[1:])
    falls = frames[-1]["falls"] - frames[0]["falls"]
    last_s = [f["values"]["CoMVelX"] for f in frames[-40:] if f["values"]["CoMVelX"] is not None]
    mean = sum(last_s) / len(last_s)
    seen = []  # the readout beside the slider, a few times over half a second (a gait's speed swings)
    for _ in range(5):
        seen.append(shown(web, "value-CoMVelX"))
        time.sleep(0.1)
    now = sorted(seen)[len(seen) // 2]
    print(f"\nvelocity-run: CoMVelX slider at 2.0: after 5 s shown {seen} m/s (median {now:.2f}), "
          f"mean over the last second {mean:.2f} m/s, falls {falls}; page speed "
          f"{shown(web, 'export-sim-speed')}x, {shown(web, 'export-fps'):.0f} fps")
    assert abs(now - 2.0) <= 0.4, f"shown speed {seen} m/s"
    assert abs(mean - 2.0) <= 0.4, f"mean speed {mean} m/s"
    assert falls == 0
    # the other controls answer as in the studio: pause, push, reset
    web.click("[data-testid=play-pause]")
    web.wait_for_function("window.__anima_play.lastFrame.paused === true")
    web.click("[data-testid=play-pause]")
    web.wait_for_function("window.__anima_play.lastFrame.paused === false")
    web.click("[data-testid=play-push]")
    web.click("[data-testid=play-reset]")
    web.wait_for_function("window.__anima_play.lastFrame.t < 0.5 && !window.__anima_play.lastFrame.paused")
    assert not web.errors, web.errors


def test_squat_follows_its_pelvis_height_slider(site, web):
    manifest = open_page(web, site.url("squat"))
    item = next(i for i in manifest["hello"]["items"] if i["label"] == "PelvisHeight")
    report = []
    for goal in (item["min"] + 0.2, item["max"] - 0.05):  # 0.6 m, then 0.95 m
        set_slider(web, "PelvisHeight", goal)
        web.wait_for_function("(g) => Math.abs(window.__anima_play.lastFrame.targets.PelvisHeight - g) < 1e-4",
                              arg=goal, timeout=10_000)
        simulate(web, 5.0)
        now = shown(web, "value-PelvisHeight")
        report.append(f"{goal:.2f} -> {now:.2f}")
        assert abs(now - goal) <= 0.1, f"pelvis at {now} m for a target of {goal} m"
    print(f"\nsquat: pelvis height target -> shown after 5 s: {', '.join(report)} m")
    assert not web.errors, web.errors


def test_hands_follow_their_targets(site, web):
    """The hand's target dropped at the start of an episode (paused, reset, set, resumed):
    hands' episodes last 3 s, so 2 s counted from the page's own steps stay in one episode
    however late this test's commands arrive."""
    manifest = open_page(web, site.url("hands"))
    item = next(i for i in manifest["hello"]["items"] if i["label"] == "LeftHand")
    web.wait_for_function("window.__anima_play.lastFrame.values.LeftHand[0] !== null")
    web.click("[data-testid=play-reset]")  # the hand where an episode starts (the initial pose)
    at_start = "(f) => f.t < 0.1 && f.values.LeftHand[0] !== null"
    web.wait_for_function(f"window.__anima_play.since(0).some({at_start})", timeout=30_000)
    start = web.evaluate(f"window.__anima_play.since(0).find({at_start}).values.LeftHand")
    # the far corner of the box from there, pulled in a little (reachable)
    goal = [lo + 0.15 * (hi - lo) if abs(s - lo) > abs(s - hi) else hi - 0.15 * (hi - lo)
            for s, lo, hi in zip(start, item["min"], item["max"])]
    web.click("[data-testid=play-pause]")
    web.wait_for_function("window.__anima_play.lastFrame.paused === true")
    web.click("[data-testid=play-reset]")
    web.evaluate("(g) => window.__anima_play.view.client.setNow('LeftHand', g)", goal)  # a dropped sphere
    web.wait_for_function("window.__anima_play.lastFrame.held.length === 3", timeout=10_000)
    paused_at = web.evaluate("window.__anima_play.lastFrame.step")
    web.click("[data-testid=play-pause]")
    steps = round(2.0 / manifest["ctrl_dt"])
    web.wait_for_function("(s) => window.__anima_play.lastFrame.step >= s", arg=paused_at + steps,
                          timeout=120_000)
    frame = next(f for f in frames_since(web, paused_at) if f["step"] >= paused_at + steps)
    now = frame["values"]["LeftHand"]
    before, after = math.dist(start, goal), math.dist(now, goal)
    print(f"\nhands: LeftHand {[round(x, 2) for x in start]} -> target {[round(g, 2) for g in goal]}: "
          f"distance {before:.2f} -> {after:.2f} m after 2 s (at t = {frame['t']} s)")
    assert frame["t"] == pytest.approx(2.0, abs=0.1), "the 2 s crossed an episode's end"
    assert before > 0.15, (start, goal)
    assert after < 0.5 * before, f"the hand is {after:.2f} m from its target (was {before:.2f})"
    shown_now = web.text_content("[data-testid='value-LeftHand']").strip("()").split(",")
    assert len(shown_now) == 3 and all(math.isfinite(float(x)) for x in shown_now), shown_now
    assert not web.errors, web.errors


# -- the folder ------------------------------------------------------------------------------

def test_the_folder_is_self_contained_and_small(site, web):
    out = site.export("velocity-run")
    files = [p for p in out.rglob("*") if p.is_file()]
    size = sum(p.stat().st_size for p in files)
    names = sorted(str(p.relative_to(out)) for p in files)
    print(f"\nvelocity-run's folder: {size / 1e6:.1f} MB in {len(files)} files")
    assert size < MAX_BYTES, f"{size / 1e6:.1f} MB: {names}"
    for required in ("index.html", "anima-web.json", "scene.xml", "policy.onnx",
                     "wasm/mujoco.wasm.gz", "wasm/ort-wasm-simd-threaded.wasm.gz"):
        assert required in names, names
    assert not [n for n in names if n.endswith(".wasm")], "uncompressed WebAssembly shipped"
    manifest = json.loads((out / "anima-web.json").read_text())
    assert manifest["format"] == "anima-web" and manifest["format_version"] == 1
    # every request the running page makes stays on this server (works offline)
    open_page(web, site.url("velocity-run"))
    web.wait_for_function("window.__anima_play.frames > 20")
    outside = [u for u in web.requests if not u.startswith(site.origin) and not u.startswith("data:")]
    assert not outside, outside
    assert web.evaluate("window.__anima.mujoco") == "3.14.0"
    assert not web.errors, web.errors


# -- the studio's button --------------------------------------------------------------------

def test_studio_button_downloads_the_runs_web_page_as_a_zip(page, studio, tmp_path):
    """The Training tab's "Export web page" on a shipped run (hands, copied into the studio's
    runs/) downloads NAME-web.zip: the folder `anima export --web` writes."""
    import zipfile

    page.get_by_test_id("tab-training").click()
    button = page.get_by_test_id("run-web-export-hands")
    button.wait_for()
    with page.expect_download(timeout=LOAD_MS) as download:
        button.click()
    path = tmp_path / "hands-web.zip"
    download.value.save_as(path)
    assert download.value.suggested_filename == "hands-web.zip"
    names = set(zipfile.ZipFile(path).namelist())
    for member in ("index.html", "policy.onnx", "anima-web.json", "scene.xml"):
        assert f"hands-web/{member}" in names, sorted(names)[:20]
    manifest = json.loads(zipfile.ZipFile(path).read("hands-web/anima-web.json"))
    assert manifest["format"] == "anima-web"
    assert page.console_errors == []
