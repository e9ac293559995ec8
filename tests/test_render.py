"""``anima render``: an mp4 of real frames, the camera tracking the pelvis, targets drawn."""

import numpy as np
import pytest

from anima import policy as policy_lib
from anima import render
from anima.cli import main
from anima.evaluate import make_env

from _runs import make_run

pytestmark = [
    pytest.mark.skipif(render.gl_platform() is None,
                       reason="no offscreen OpenGL here (EGL or OSMesa): " + render.MISSING_GL),
    pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning"),  # ffmpeg's Popen under JAX
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("run"))


def decode(path):
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]


@pytest.mark.slow
def test_render_writes_an_mp4_of_real_frames(run_dir, tmp_path, capsys):
    out = tmp_path / "walk.mp4"
    assert main(["render", str(run_dir), "--out", str(out), "--seconds", "1",
                 "--set", "LeftHand.z=1.5"]) == 0
    assert "40 frames at 40 fps" in capsys.readouterr().out
    assert out.stat().st_size > 10_000
    meta, frames = decode(out)
    assert meta["size"] == (render.WIDTH, render.HEIGHT) and len(frames) == 40
    for img in (frames[0], frames[-1]):
        assert img.std() > 20                         # not blank
        assert len(np.unique(img.reshape(-1, 3)[::97], axis=0)) > 50  # a picture, not a fill
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1  # it moves


@pytest.mark.slow
def test_render_writes_a_png_frame_strip(run_dir, tmp_path, capsys):
    out = tmp_path / "strip.png"
    assert main(["render", str(run_dir), "--out", str(out), "--seconds", "1", "--frames", "4"]) == 0
    assert "a strip of 4 frames" in capsys.readouterr().out
    import zlib

    data = out.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (w, h) == (4 * render.WIDTH // 2, render.HEIGHT // 2)
    idat = data.index(b"IDAT")
    n = int.from_bytes(data[idat - 4:idat], "big")
    rows = np.frombuffer(zlib.decompress(data[idat + 4:idat + 4 + n]), np.uint8).reshape(h, -1)
    img = rows[:, 1:].reshape(h, w, 3)  # filter byte 0 on each row
    assert img.std() > 20
    left, right = img[:, : w // 4], img[:, -w // 4:]
    assert np.abs(left.astype(int) - right).mean() > 1  # frames from different times


@pytest.mark.slow
def test_targets_are_drawn_as_markers(run_dir):
    pol = policy_lib.load(run_dir)
    env = make_env(pol, 1)
    renderer = render.Renderer(env, 160, 128)
    try:
        _, _, _, _, info = env.step(pol.act(env.reset()))
        targets, values = info["targets"][0].copy(), info["values"][0]
        k = env.channel_names.index("LeftHand.x")
        # put the target in front of the pelvis, where the tracking camera looks
        targets[k:k + 3] = env.backend.raw().xpos[0, env.layout.body_ids[env.static.root]] + [0, 0, 0.3]
        with_marker = renderer.frame(targets, values)
        far = targets.copy()
        far[k:k + 3] = [1e3, 1e3, -1e3]
        without = renderer.frame(far, values)
    finally:
        renderer.close()
    assert np.abs(with_marker.astype(int) - without).sum(-1).astype(bool).mean() > 0.002


def test_render_mistakes_are_one_line_errors(run_dir, tmp_path, capsys):
    for out in (tmp_path / "walk.gif", tmp_path / "nowhere" / "walk.mp4"):  # .png is a strip
        assert main(["render", str(run_dir), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(out) in err
