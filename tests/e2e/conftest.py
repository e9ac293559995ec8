"""End-to-end fixtures: a real `anima studio` subprocess and Debian's headless Chromium
driven by Playwright (never a downloaded browser: `playwright install` is not used).

Fixtures:

- ``studio``  (session): the running server, ``studio.url`` (``http://127.0.0.1:PORT``),
  ``studio.workspace`` (its workspace folder, a Path: put specs, poses and runs there),
  ``studio.api(method, path, body=None)`` (a JSON call, returns (status, data)).
- ``browser`` (session): a Playwright Chromium ``Browser``.
- ``page``    (function): a fresh browser context and page, already at ``studio.url``
  with the studio page loaded; ``page.console_errors`` collects the page's console
  errors and uncaught exceptions (not the browser's notes on 4xx API answers).

``canvas_variance(page, selector)`` measures how far a canvas is from blank (the pixel
value spread, read back in the page).

The whole folder is skipped when /usr/bin/chromium is missing (`make test` installs it).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path(os.environ.get("ANIMA_CHROMIUM", "/usr/bin/chromium"))
STATIC_INDEX = REPO / "anima" / "studio" / "static" / "index.html"
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist"]
START_TIMEOUT_S = 120  # a busy 2-core machine imports jax and mujoco slowly

# tests/ holds helpers (tests/_runs.py: make_run) that e2e tests may import
sys.path.insert(0, str(REPO / "tests"))


def pytest_collection_modifyitems(config, items):
    if CHROMIUM.exists():
        return
    skip = pytest.mark.skip(reason=f"{CHROMIUM} is missing (`make test` installs Debian's "
                                   "chromium; or `apt-get install chromium`)")
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(skip)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Studio:
    url: str
    workspace: Path
    proc: subprocess.Popen
    log: Path

    def api(self, method: str, path: str, body=None, timeout: float = 60.0):
        """(status, JSON) of one API call."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method,
                                     headers={"Content-Type": "application/json",
                                              "Origin": self.url})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return r.status, json.loads(r.read() or b"null")
        except urllib.error.HTTPError as err:
            raw = err.read()
            try:
                return err.code, json.loads(raw)
            except ValueError:
                return err.code, raw.decode(errors="replace")

    def log_text(self) -> str:
        try:
            return self.log.read_text(errors="replace")[-4000:]
        except OSError:
            return ""


@pytest.fixture(scope="session")
def studio(tmp_path_factory):
    if not STATIC_INDEX.is_file():
        pytest.fail("the studio page is not built (anima/studio/static/index.html is missing): "
                    "run `make web`", pytrace=False)
    base = tmp_path_factory.mktemp("e2e")
    workspace = base / "workspace"
    log = base / "studio.log"
    port = _free_port()
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "PYTHONUNBUFFERED": "1"}
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "anima.cli", "studio", "--workspace", str(workspace),
             "--port", str(port)], cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)
    server = Studio(f"http://127.0.0.1:{port}", workspace, proc, log)
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        if proc.poll() is not None:
            pytest.fail(f"anima studio exited ({proc.returncode}):\n{server.log_text()}", pytrace=False)
        try:
            with urllib.request.urlopen(server.url + "/api", timeout=5) as r:
                if r.status == 200:
                    break
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError):
            pass
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"anima studio did not answer in {START_TIMEOUT_S} s:\n{server.log_text()}",
                        pytrace=False)
        time.sleep(0.3)
    yield server
    proc.send_signal(signal.SIGINT)  # stops its runs (each checkpoints), then exits
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser, studio):
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(30_000)
    pg = context.new_page()
    pg.console_errors = []

    def on_console(m):  # the API's 4xx answers (a spec the editor checks) are expected
        if m.type == "error" and not re.search(r"status of 4\d\d", m.text):
            pg.console_errors.append(m.text)
    pg.on("console", on_console)
    pg.on("pageerror", lambda e: pg.console_errors.append(str(e)))
    pg.goto(studio.url + "/")
    pg.wait_for_selector("[data-testid=tab-spec]")
    yield pg
    context.close()


def canvas_variance(page, selector: str = "canvas") -> float:
    """The spread of a canvas's pixels: the variance of its grey levels (0..255) over a
    grid of samples, read with drawImage into a 2D canvas in the page (a WebGL canvas
    needs preserveDrawingBuffer, or a render just before: CharacterScene renders on
    demand and keeps its buffer). 0 for a blank (single-colour) canvas."""
    return page.evaluate(
        """(sel) => {
            const c = document.querySelector(sel);
            if (!c) return -1;
            const w = 160, h = Math.max(1, Math.round(160 * c.height / Math.max(1, c.width)));
            const o = document.createElement('canvas'); o.width = w; o.height = h;
            const g = o.getContext('2d');
            g.drawImage(c, 0, 0, w, h);
            const d = g.getImageData(0, 0, w, h).data;
            let n = 0, s = 0, s2 = 0;
            for (let i = 0; i < d.length; i += 4) {
                const v = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
                n++; s += v; s2 += v * v;
            }
            const m = s / n;
            return s2 / n - m * m;
        }""", selector)


def png_pixels(data: bytes) -> tuple[int, int, int, bytes]:
    """Decode an 8-bit, non-interlaced PNG (what Chromium's screenshots are): (width,
    height, channels, raw pixel bytes row after row). No PIL needed."""
    import struct
    import zlib

    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0, "only 8-bit non-interlaced PNGs"
            channels = {0: 1, 2: 3, 4: 2, 6: 4}[color]
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    out = bytearray()
    prev = bytearray(stride)
    i = 0
    for _ in range(height):
        ftype, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if ftype == 1:
                line[x] = (line[x] + a) & 255
            elif ftype == 2:
                line[x] = (line[x] + b) & 255
            elif ftype == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line
        prev = line
    return width, height, channels, bytes(out)


def screenshot_stats(png: bytes) -> tuple[float, int]:
    """(grey-level variance, number of distinct colours) of a PNG screenshot, sampled
    on a grid of about 100 x 100 points: both 0 / 1 for a blank image."""
    w, h, ch, px = png_pixels(png)
    step_x, step_y = max(1, w // 100), max(1, h // 100)
    greys, colours = [], set()
    for y in range(0, h, step_y):
        for x in range(0, w, step_x):
            o = (y * w + x) * ch
            rgb = tuple(px[o:o + 3]) if ch >= 3 else (px[o],) * 3
            colours.add(rgb)
            greys.append(0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2])
    mean = sum(greys) / len(greys)
    return sum((g - mean) ** 2 for g in greys) / len(greys), len(colours)


# -- the spec editor ---------------------------------------------------------------------

SPEC_WAIT_MS = 60_000  # a check on a busy 2-core machine


def spec_state(page) -> dict:
    """The spec editor's draft, as plain JSON."""
    return page.evaluate("() => JSON.parse(JSON.stringify(window.animaStudio.store.spec))")


def wait_spec_valid(page) -> None:
    """Until the editor's latest check says the draft is valid."""
    from playwright.sync_api import expect

    status = page.get_by_test_id("spec-status")
    expect(status).to_have_attribute("data-valid", "1", timeout=SPEC_WAIT_MS)
    expect(status).to_have_text(re.compile(r"^valid"), timeout=SPEC_WAIT_MS)


def set_slider(page, channel: str, value: float):
    """Move a range input as a person does: its value, then input and change events."""
    page.eval_on_selector(f"[data-testid='slider-{channel}']", """(el, v) => {
        el.value = String(v);
        el.dispatchEvent(new Event('input', {bubbles: true}));
        el.dispatchEvent(new Event('change', {bubbles: true}));
    }""", value)
