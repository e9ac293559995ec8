"""The Play view in a real Chromium against a real `anima studio`: a trained run steered
with a slider (the simulation's target changes, the hand moves toward it), a click on the
ground moving a horizontal target, the 3D view drawn (not blank), frames at >= 30/s,
two windows on one run, errors and a closed socket shown.

The page exposes its state as ``window.__anima_play`` (lastFrame, hello, fps, frames,
targets, errors, state, screenOf, groundAt, follow, view), so nothing here reads pixels
except the blank-view check.
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import time

import pytest

from _runs import make_run  # tests/_runs.py (the conftest puts tests/ on sys.path)
from conftest import canvas_variance, set_slider

pytest.importorskip("playwright")

# tests/test_train.py's reaching task: both hands to targets, every other body locked.
REACH_YAML = """\
character: walker
realtime_positions:
- label: LeftHand
  min: [0.1, 0.1, 0.9]
  max: [0.5, 0.5, 1.5]
  generation: random_at_episode_start
  error_reward: {tol_min: 0.0, tol_max: 0.6, priority: 0.5}
- label: RightHand
  min: [0.1, -0.5, 0.9]
  max: [0.5, -0.1, 1.5]
  generation: random_at_episode_start
  error_reward: {tol_min: 0.0, tol_max: 0.6, priority: 0.5}
locks:
  pelvis: [rotation, translation]
  spine: [rotation, translation]
  chest: [rotation, translation]
  head: [rotation, translation]
  left_thigh: [rotation, translation]
  left_shin: [rotation, translation]
  left_foot: [rotation, translation]
  right_thigh: [rotation, translation]
  right_shin: [rotation, translation]
  right_foot: [rotation, translation]
termination: {head_below: null, ground_contact: false, max_seconds: 2.0}
training: {preset: fast, gamma: 0.95}
"""
# 80k decisions: about 65 s on a busy 2-core machine; the hand then tracks a target
# 0.45 m away to within ~0.1 m (150k, as tests/test_train.py, gets ~0.02 but takes 2 min).
REACH_STEPS = 80_000

# presets/path.yaml's horizontal pelvis target (an untrained policy: only the target matters)
PATH_YAML = """
realtime_positions: [{label: Pelvis, min: [-1, -1, 0], max: [1, 1, 0], horizontal_only: true,
                      generation: random_during_episode, interval_s: 2.0}]
rewards: [{label: HeadHeightRelFeet, objective: maximize, tol_min: 0, tol_max: 1.4, priority: 0.3}]
"""

MIN_FPS = 30.0
SHIPPED = "hands"  # presets/hands/: a trained two-hand reaching policy


@pytest.fixture(scope="module", autouse=True)
def reach_training(studio, tmp_path_factory):
    """`anima train` of the reaching task into the studio's runs/, started when this module
    starts so that it trains while the tests that do not need it run; stopped at the end.
    (The spec file stays outside the workspace: other modules' tests list its specs.)"""
    if any((studio.workspace / "runs" / SHIPPED / "checkpoints").glob("*.ckpt")):
        yield None  # the shipped presets/hands policy, copied in by the studio: no training
        return
    spec = tmp_path_factory.mktemp("reach") / "reach.yaml"
    spec.write_text(REACH_YAML)
    run = studio.workspace / "runs" / "reach"
    reuse = os.environ.get("ANIMA_E2E_REACH_RUN")  # a run trained before (for quick reruns)
    if reuse:
        shutil.copytree(reuse, run)
        yield None
        return
    log = open(spec.with_suffix(".log"), "w")
    proc = subprocess.Popen([sys.executable, "-m", "anima.cli", "train", str(spec), "--run-dir", str(run),
                             "--steps", str(REACH_STEPS)], stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "JAX_PLATFORMS": "cpu"})
    proc.log = spec.with_suffix(".log")
    proc.started = time.monotonic()
    yield proc
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    log.close()


@pytest.fixture
def reach_run(reach_training, studio):
    """The trained reaching run's name: the shipped hands preset (presets/hands/, which
    a new workspace gets in runs/), else the reaching task trained above (waits)."""
    if any((studio.workspace / "runs" / SHIPPED / "checkpoints").glob("*.ckpt")):
        return SHIPPED
    if reach_training is not None:
        try:
            rc = reach_training.wait(timeout=600)
        except subprocess.TimeoutExpired:
            pytest.fail("the reaching run did not finish training in 600 s")
        out = reach_training.log.read_text()
        assert rc == 0, out[-3000:]
        print(f"\ntrained reach: {REACH_STEPS} steps, done {time.monotonic() - reach_training.started:.1f} s "
              "after the module started")
    return "reach"


@pytest.fixture(scope="module")
def path_run(studio):
    make_run(studio.workspace / "runs" / "path", text=PATH_YAML)
    return "path"


def open_run(page, run: str, frames: int = 5):
    page.click("[data-testid=tab-play]")
    page.click("[data-testid=play-refresh]")
    page.wait_for_selector(f"[data-testid=play-run] option[value='{run}']", state="attached")
    page.select_option("[data-testid=play-run]", run)
    page.wait_for_function("([run, n]) => window.__anima_play && window.__anima_play.run === run"
                           " && window.__anima_play.frames >= n", arg=[run, frames], timeout=60_000)
    assert page.evaluate("window.__anima_play.hello.items.length") >= 1


def page_errors(page):
    """The page's console errors and exceptions, less failed resource loads (a missing
    favicon, other views' requests)."""
    return [e for e in page.console_errors if not e.startswith("Failed to load resource")]


def last_frame(page):
    return page.evaluate("window.__anima_play.lastFrame")


def test_click_on_the_ground_moves_the_horizontal_target(page, path_run):
    open_run(page, path_run)
    page.evaluate("window.__anima_play.follow(false)")  # a still camera: the click lands where aimed
    box = page.locator("[data-testid=play-canvas] canvas").bounding_box()
    seen = []
    for fx, fy in ((0.3, 0.8), (0.7, 0.75)):  # two points on the ground in the lower part of the view
        x, y = round(box["x"] + fx * box["width"]), round(box["y"] + fy * box["height"])
        expected = page.evaluate("([x, y]) => window.__anima_play.groundAt(x, y)", [x, y])
        assert expected is not None, "no ground under the pointer"
        back = page.evaluate("(p) => window.__anima_play.screenOf(p)", expected)
        assert back["visible"] and abs(back["x"] - x) < 0.5 and abs(back["y"] - y) < 0.5, back
        page.mouse.click(x, y)
        page.wait_for_function(
            "([x, y]) => { const t = window.__anima_play.lastFrame.targets.Pelvis;"
            " return Math.abs(t[0] - x) < 1e-3 && Math.abs(t[1] - y) < 1e-3; }",
            arg=expected[:2], timeout=5_000)
        f = last_frame(page)
        assert sorted(f["held"]) == ["Pelvis.x", "Pelvis.y"]
        ring = page.evaluate("window.__anima_play.view.scene.markers.get('Pelvis').target.position.toArray()")
        assert abs(ring[0] - expected[0]) < 1e-3 and abs(ring[1] - expected[1]) < 1e-3
        seen.append(expected)
    assert abs(seen[0][0] - seen[1][0]) + abs(seen[0][1] - seen[1][1]) > 0.2, seen  # it moved
    # a drag (orbiting the camera) is not a click: the target stays
    held = last_frame(page)["targets"]["Pelvis"]
    page.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.7)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.6, steps=5)
    page.mouse.up()
    time.sleep(0.3)
    assert last_frame(page)["targets"]["Pelvis"][:2] == held[:2]
    assert not page_errors(page), page_errors(page)


def test_two_windows_on_one_run_both_stream_independently(page, path_run, studio):
    # a window of its own: a second tab in the same window would be a hidden tab, which
    # the browser deprioritises, and it would measure the browser rather than the studio
    window = page.context.browser.new_context(viewport={"width": 1280, "height": 900})
    other = window.new_page()
    other.goto(studio.url + "/")
    other.wait_for_selector("[data-testid=tab-spec]")
    open_run(page, path_run)
    open_run(other, path_run)
    counts = [p.evaluate("window.__anima_play.frames") for p in (page, other)]
    time.sleep(1.0)
    after = [p.evaluate("window.__anima_play.frames") for p in (page, other)]
    assert all(b - a >= 20 for a, b in zip(counts, after)), (counts, after)
    # steering one does not move the other
    page.evaluate("window.__anima_play.view.client.setNow('Pelvis', [0.5, 0.5])")
    page.wait_for_function("window.__anima_play.lastFrame.held.length === 2")
    time.sleep(0.2)
    assert other.evaluate("window.__anima_play.lastFrame.held") == []
    window.close()


def test_controls_errors_and_a_closed_socket_are_shown(page, path_run):
    open_run(page, path_run)
    page.click("[data-testid=play-pause]")
    page.wait_for_function("window.__anima_play.lastFrame.paused === true")
    assert page.text_content("[data-testid=play-pause]") == "Resume"
    page.click("[data-testid=play-pause]")
    page.wait_for_function("window.__anima_play.lastFrame.paused === false")
    page.click("[data-testid=play-push]")
    page.click("[data-testid=play-reset]")
    page.wait_for_function("window.__anima_play.lastFrame.t < 0.5")
    # a refused message: the error is shown, frames keep coming
    page.evaluate("window.__anima_play.view.client.send({type: 'set', label: 'Nope', value: 1})")
    page.wait_for_selector("[data-testid=play-error] >> text=not a real-time item")
    n = page.evaluate("window.__anima_play.frames")
    page.wait_for_function("(n) => window.__anima_play.frames > n + 5", arg=n)
    # a run that cannot play: its error, the closed socket, a reconnect button
    page.evaluate("window.__anima_play.view.connect('no-such-run')")
    page.wait_for_selector("[data-testid=play-reconnect]", state="visible")
    assert "closed" in page.text_content("[data-testid=play-status]")
    assert page.text_content("[data-testid=play-error]").strip()
    # another view asks for a good run (the training list's "play" link): it streams again
    page.evaluate("(r) => window.dispatchEvent(new CustomEvent('anima-play-run', {detail: r}))", path_run)
    page.wait_for_function("(r) => window.__anima_play.run === r && window.__anima_play.frames > 3", arg=path_run)
    assert page.is_hidden("[data-testid=play-reconnect]")


def test_slider_moves_the_target_and_the_hand_follows(page, reach_run):
    open_run(page, reach_run)
    hello = page.evaluate("window.__anima_play.hello")
    hand = next(i for i in hello["items"] if i["label"] == "LeftHand")
    k = max(range(3), key=lambda j: hand["max"][j] - hand["min"][j])  # z: 0.9..1.5
    axis = "xyz"[k]
    channel = f"LeftHand.{axis}"
    lo, hi = hand["min"][k], hand["max"][k]
    page.wait_for_function("window.__anima_play.lastFrame.values.LeftHand[0] !== null")
    now = last_frame(page)["values"]["LeftHand"][k]
    goal = lo if abs(now - lo) > abs(now - hi) else hi
    step = float(page.get_attribute(f"[data-testid='slider-{channel}']", "step"))
    step0 = last_frame(page)["step"]
    set_slider(page, channel, goal)
    # (a) the simulation's target for that channel becomes the slider's value
    page.wait_for_function("([k, g]) => Math.abs(window.__anima_play.lastFrame.targets.LeftHand[k] - g) < 1e-4",
                           arg=[k, goal], timeout=5_000)
    f = last_frame(page)
    assert channel in f["held"], f["held"]
    assert abs(f["targets"]["LeftHand"][k] - goal) <= step
    page.wait_for_function("([c, g]) => document.querySelector(`[data-testid='target-${c}']`).textContent"
                           " === g.toFixed(2)", arg=[channel, goal])
    # (b) the measured value gets closer to it within a few seconds: the frames the page
    # received (its history), from the first that carries the new target
    time.sleep(3.0)
    frames = page.evaluate("(s) => window.__anima_play.since(s)", step0)
    first = next(i for i, fr in enumerate(frames) if abs(fr["targets"]["LeftHand"][k] - goal) < 1e-4)
    held = frames[first:]
    assert all(abs(fr["targets"]["LeftHand"][k] - goal) < 1e-4 for fr in held)  # held, across resets too
    start = next(fr["values"]["LeftHand"][k] for fr in reversed(frames[:first + 1])
                 if fr["values"]["LeftHand"][k] is not None)
    before = abs(start - goal)
    dists = [abs(fr["values"]["LeftHand"][k] - goal) for fr in held[1:] if fr["values"]["LeftHand"][k] is not None]
    best = min(dists)
    print(f"\n{channel}: {now:.3f} -> target {goal}, distance {before:.3f} -> {best:.3f} m "
          f"(min over {len(held)} frames)")
    assert before > 0.2, (now, goal, before)
    assert best < 0.5 * before, (before, dists)
    # the readout shows the measured value
    shown = page.text_content(f"[data-testid='value-{channel}']")
    assert shown not in ("", "–") and abs(float(shown) - goal) < 1.0, shown
    # release: the target follows its generation again
    page.click("[data-testid='release-LeftHand']")
    page.wait_for_function("window.__anima_play.lastFrame.held.length === 0", timeout=5_000)
    # drag the target sphere upward on the screen: the 3D target follows, the camera does not orbit
    page.evaluate("window.__anima_play.follow(false)")
    page.click("[data-testid=play-pause]")  # a still target to grab
    page.wait_for_function("window.__anima_play.lastFrame.paused === true")
    start = last_frame(page)["targets"]["LeftHand"]
    cam = page.evaluate("window.__anima_play.view.scene.camera.position.toArray()")
    at = page.evaluate("(p) => window.__anima_play.screenOf(p)", start)
    assert at["visible"], at
    page.mouse.move(at["x"], at["y"])
    page.mouse.down()
    page.mouse.move(at["x"], at["y"] - 60, steps=8)
    page.mouse.up()
    page.wait_for_function("window.__anima_play.lastFrame.held.length === 3", timeout=5_000)
    f = last_frame(page)
    assert sorted(f["held"]) == ["LeftHand.x", "LeftHand.y", "LeftHand.z"]
    moved = f["targets"]["LeftHand"]
    assert moved[2] > start[2] + 0.05, (start, moved)  # up on the screen: up in the world (z)
    assert page.evaluate("window.__anima_play.view.scene.camera.position.toArray()") == cam
    page.click("[data-testid=play-pause]")
    assert not page_errors(page), page_errors(page)


def test_the_view_is_drawn_and_frames_arrive_at_30_per_s(page, path_run, tmp_path):
    open_run(page, path_run)
    time.sleep(1.0)
    # >= 30 frames/s, measured in the page over 3 s
    rate = page.evaluate("""() => new Promise((done) => {
        const p = window.__anima_play, n0 = p.frames, t0 = performance.now();
        setTimeout(() => done((p.frames - n0) * 1000 / (performance.now() - t0)), 3000);
    })""")
    shown = float(page.text_content("[data-testid=play-fps]"))
    print(f"\nplay frames/s in the page: {rate:.1f} (status line: {shown:.1f})")
    assert rate >= MIN_FPS, f"{rate:.1f} frames/s < {MIN_FPS}"
    assert shown >= MIN_FPS * 0.9, shown
    # the 3D view is not blank: the screenshot's pixels vary (a blank canvas: 0)
    from PIL import Image

    png = page.locator("[data-testid=play-canvas]").screenshot(path=str(tmp_path / "play.png"))
    img = Image.open(io.BytesIO(png)).convert("L")
    px = list(img.resize((160, 120)).tobytes())
    mean = sum(px) / len(px)
    var = sum((p - mean) ** 2 for p in px) / len(px)
    assert var > 50, f"the play view looks blank (grey variance {var:.1f})"
    assert canvas_variance(page, "[data-testid=play-canvas] canvas") > 50
    # the character is in view: its pelvis projects inside the canvas
    pelvis = last_frame(page)["bodies"]["pelvis"][:3]
    assert page.evaluate("(p) => window.__anima_play.screenOf(p).visible", pelvis)
