"""``anima render DIR --out FILE.mp4 [--seconds S] [--set LABEL=VALUE ...]``.

One simulation under the deterministic policy, drawn by MuJoCo's offscreen
renderer at every control step (subsampled to at most 60 frames per second),
with a camera tracking the pelvis, the real-time targets drawn as markers and
written to an H.264 mp4 by ffmpeg (the binary that imageio-ffmpeg ships):

- a position target: a translucent sphere in the item's colour, a small solid
  sphere on the body that tracks it and a line between them; a
  ``horizontal_only`` target is a disc on the ground;
- a text overlay (top left): the time, each scalar's target and current value,
  each position target and its distance from the body.

The OpenGL platform is EGL or OSMesa, whichever works here (``MUJOCO_GL`` /
``PYOPENGL_PLATFORM`` set to one of them choose it): each is tried in a
subprocess first, since PyOpenGL binds one platform per process.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

from anima import scenes
from anima.errors import UsageError

WIDTH, HEIGHT = 640, 480
MAX_FPS = 60.0
PLATFORMS = ("egl", "osmesa")
COLOURS = [(0.95, 0.35, 0.2), (0.2, 0.55, 0.95), (0.3, 0.8, 0.3), (0.9, 0.75, 0.15),
           (0.7, 0.35, 0.85), (0.2, 0.8, 0.8)]
MISSING_GL = ("offscreen rendering needs EGL or OSMesa: install Debian's libegl1 libegl-mesa0 "
              "libgl1-mesa-dri libgbm1 (or libosmesa6), or set MUJOCO_GL")

_PROBE = """
import mujoco.{0} as m
c = m.GLContext(16, 16)
c.make_current()
import mujoco
model = mujoco.MjModel.from_xml_string("<mujoco/>")
mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
c.free()
"""


def _works(platform: str) -> bool:
    env = {**os.environ, "MUJOCO_GL": platform, "PYOPENGL_PLATFORM": platform}
    try:
        with warnings.catch_warnings():  # JAX warns about fork; the child execs at once
            warnings.simplefilter("ignore", RuntimeWarning)
            res = subprocess.run([sys.executable, "-c", _PROBE.format(platform)], env=env,
                                 capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


@functools.cache
def gl_platform() -> str | None:
    """The OpenGL platform offscreen rendering uses here ('egl' or 'osmesa'), or None."""
    bound = os.environ.get("PYOPENGL_PLATFORM", "").lower() if "OpenGL" in sys.modules else ""
    if bound:  # PyOpenGL is imported: its platform is fixed for this process
        return bound if bound in PLATFORMS and _works(bound) else None
    asked = os.environ.get("MUJOCO_GL", "").lower()
    order = [asked] if asked in PLATFORMS else list(PLATFORMS)
    return next((p for p in order if _works(p)), None)


VIEW_HEIGHT = 1.7  # m: the scenes' camera views frame a character this tall (the Walker)


def _size_scale(char) -> float:
    """The camera distance factor for ``char``: smaller characters (in height and in
    length or width) are filmed closer, down to half the distance; larger ones as the
    Walker."""
    from anima.characters.size import standing

    stature = standing(char)
    return float(np.clip(max(stature.height, stature.span) / VIEW_HEIGHT, 0.5, 1.0))


def _gl_context(width: int, height: int):
    platform = gl_platform()
    if platform is None:
        raise UsageError(MISSING_GL)
    os.environ.setdefault("PYOPENGL_PLATFORM", platform)
    if platform == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    ctx = GLContext(width, height)
    ctx.make_current()
    return ctx


class Renderer:
    """Offscreen frames of one simulation of an :class:`anima.env.Env`."""

    def __init__(self, env, width: int = WIDTH, height: int = HEIGHT, sim: int = 0):
        import mujoco

        self.env, self.sim = env, sim
        self.width, self.height = width, height
        model = env.model
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
        self.model = model
        self._gl = _gl_context(width, height)
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        # software OpenGL: shadows cost 4x the rest of a frame, reflections some more
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.option = mujoco.MjvOption()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        st = env.static
        self.camera.trackbodyid = int(st.layout.body_ids[st.root])
        distance, self.camera.azimuth, self.camera.elevation = \
            scenes.camera_view(env.spec.scene.type)
        self.camera.distance = distance * _size_scale(env.spec.character_desc)
        self.viewport = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._mj = mujoco

    def _add(self, kind, size, pos, rgba, mat=None):
        mj, scn = self._mj, self.scene
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        mj.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel() if mat is None else mat, np.asarray(rgba, np.float32))
        scn.ngeom += 1
        return g

    def _markers(self, targets, values):
        """Target markers into the scene; returns the overlay text for scalar items."""
        mj = self._mj
        st = self.env.static
        n_s = len(st.scalar_labels)
        lines = []
        for i, label in enumerate(st.scalar_labels):
            lines.append((label, f"target {targets[i]:.3f}   now {values[i]:.3f}"))
        for j, label in enumerate(st.position_labels):
            colour = COLOURS[j % len(COLOURS)]
            k = n_s + 3 * j
            tgt, cur = targets[k:k + 3].astype(float), values[k:k + 3].astype(float)
            delta = (tgt - cur) * ([1.0, 1.0, 0.0] if st.horizontal[j] else 1.0)
            lines.append((label, f"target ({', '.join(f'{v:.2f}' for v in tgt)})   "
                                 f"off by {np.linalg.norm(delta):.2f} m"))
            if st.horizontal[j]:
                tgt = np.array([tgt[0], tgt[1], 0.005])
                self._add(mj.mjtGeom.mjGEOM_CYLINDER, [0.12, 0.005, 0], tgt, (*colour, 0.6))
                cur = np.array([cur[0], cur[1], 0.005])
                self._add(mj.mjtGeom.mjGEOM_CYLINDER, [0.05, 0.006, 0], cur, (*colour, 1.0))
            else:
                self._add(mj.mjtGeom.mjGEOM_SPHERE, [0.06, 0, 0], tgt, (*colour, 0.45))
                self._add(mj.mjtGeom.mjGEOM_SPHERE, [0.025, 0, 0], cur, (*colour, 1.0))
            g = self._add(mj.mjtGeom.mjGEOM_LINE, [0, 0, 0], np.zeros(3), (*colour, 0.8))
            if g is not None:
                mj.mjv_connector(g, mj.mjtGeom.mjGEOM_LINE, 2.0, tgt, cur)
        return lines

    def frame(self, targets, values, t: float | None = None) -> np.ndarray:
        """The current picture, uint8 [H, W, 3], with markers for ``targets`` (channels)."""
        mj = self._mj
        data = self.env.backend.get_data(self.sim)
        mj.mjv_updateScene(self.model, data, self.option, None, self.camera,
                           mj.mjtCatBit.mjCAT_ALL, self.scene)
        lines = self._markers(np.asarray(targets), np.asarray(values))
        if t is not None:
            lines.insert(0, ("time", f"{t:.2f} s"))
        mj.mjr_render(self.viewport, self.scene, self.context)
        if lines:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, mj.mjtGridPos.mjGRID_TOPLEFT, self.viewport,
                           "\n".join(a for a, _ in lines), "\n".join(b for _, b in lines),
                           self.context)
        mj.mjr_readPixels(self._rgb, None, self.viewport, self.context)
        return np.flipud(self._rgb).copy()

    def close(self):
        if self._gl is not None:
            self.context.free()
            self._gl.free()
            self._gl = None


def frames(pol, seconds: float, holds=None, width: int = WIDTH, height: int = HEIGHT,
           without_locks: bool | None = None):
    """(fps, generator of uint8 [H, W, 3] frames) of ``pol`` playing for ``seconds``
    (``without_locks``: as in :func:`anima.evaluate.unlocked`)."""
    from anima.evaluate import make_env

    env = make_env(pol, 1, holds, without_locks=without_locks)
    every = max(1, int(np.ceil(1.0 / (env.ctrl_dt * MAX_FPS))))
    fps = 1.0 / (env.ctrl_dt * every)
    n_steps = int(round(seconds / env.ctrl_dt))

    def gen():
        renderer = Renderer(env, width, height)
        try:
            obs = env.reset()
            for k in range(1, n_steps + 1):
                obs, _, _, _, info = env.step(pol.act(obs))
                if k % every == 0:  # markers: this step's targets and values (before a reset)
                    yield renderer.frame(info["targets"][0], info["values"][0], k * env.ctrl_dt)
        finally:
            renderer.close()
            env.close()

    return fps, gen()


def write_mp4(path, fps: float, frames_iter, width: int = WIDTH, height: int = HEIGHT) -> int:
    """Encode ``frames_iter`` as H.264 mp4; returns the number of frames written."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", quality=7, macro_block_size=16,
                                         ffmpeg_log_level="error")
    n = 0
    try:
        with warnings.catch_warnings():  # JAX warns about fork; Popen execs ffmpeg at once
            warnings.simplefilter("ignore", RuntimeWarning)
            writer.send(None)
        for img in frames_iter:
            writer.send(np.ascontiguousarray(img))
            n += 1
    finally:
        writer.close()
    return n


def write_png(path, img: np.ndarray) -> None:
    """A uint8 [H, W, 3] image as an 8-bit RGB PNG (zlib, no other dependency)."""
    import struct
    import zlib

    h, w, _ = img.shape
    raw = b"".join(b"\x00" + np.ascontiguousarray(row).tobytes() for row in img)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def strip(frames_iter, n_total: int, count: int, scale: int = 2) -> np.ndarray:
    """``count`` frames evenly spread over the ``n_total`` of ``frames_iter``, side by
    side, each shrunk by ``scale``."""
    picks = set(np.linspace(0, n_total - 1, count).round().astype(int).tolist())
    chosen = [img[::scale, ::scale] for k, img in enumerate(frames_iter) if k in picks]
    return np.concatenate(chosen, axis=1)


def render(pol, out, seconds: float, holds=None, strip_frames: int = 6,
           without_locks: bool | None = None) -> dict:
    """Render ``pol`` to ``out``: an mp4 video, or a .png strip of ``strip_frames``
    frames spread over the run; returns {"frames", "fps", "seconds"}."""
    fps, gen = frames(pol, seconds, holds, without_locks=without_locks)
    if Path(out).suffix.lower() == ".png":
        n_total = int(round(seconds * fps))
        write_png(out, strip(gen, n_total, min(strip_frames, n_total)))
        return {"frames": min(strip_frames, n_total), "fps": fps, "seconds": seconds}
    n = write_mp4(out, fps, gen)
    return {"frames": n, "fps": fps, "seconds": seconds}


def cli(args) -> int:
    from anima import policy as policy_lib
    from anima.evaluate import parse_holds

    out = Path(args.out)
    if out.suffix.lower() not in (".mp4", ".png"):
        raise UsageError(f"--out {args.out}: must be an .mp4 video or a .png frame strip")
    if not out.parent.is_dir():
        raise UsageError(f"--out {args.out}: folder {out.parent} does not exist")
    pol = policy_lib.load(args.run_dir)
    holds = parse_holds(pol.spec, args.set)
    if gl_platform() is None:
        raise UsageError(MISSING_GL)
    result = render(pol, out, args.seconds, holds, strip_frames=args.frames,
                    without_locks=args.without_locks)
    if out.suffix.lower() == ".png":
        print(f"wrote {out}: a strip of {result['frames']} frames over {args.seconds:g} s")
    else:
        print(f"wrote {out}: {result['frames']} frames at {result['fps']:g} fps")
    return 0
