"""How fast the exported page (`anima export RUN --web OUT`) runs in headless Chromium.

For each preset: export it (unless --out holds it already), serve the folder with
Python's http.server, open it in Debian's Chromium (software WebGL: SwiftShader, as the
end-to-end tests) and read the page's own counters (window.__anima.counters()):

- real time: simulated seconds per wall-clock second the page keeps (1.00 = real time)
  and the frames it draws per second, over MEASURE_S after WARMUP_S;
- flat out: in manual mode (?manual=1), the page's step(n) timed: how many simulated
  seconds per wall second the engine (MuJoCo WASM + ONNX Runtime Web, in its worker)
  could run, the drawing included;
- the studio, for the same preset: `anima studio` on a fresh workspace (which copies
  the shipped presets into its runs/), its play socket read for MEASURE_S after
  WARMUP_S: the simulated seconds per wall second it streams and its frames per second
  (the physics and the policy in the Python server; the page only draws).

    .venv/bin/python benchmarks/web_export_speed.py [--presets velocity-run squat hands]
        [--out DIR] [--seconds 10]

Prints one line per preset and a JSON object with every number (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import functools
import http.server
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("ANIMA_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist"]
WARMUP_S = 3.0
FLAT_OUT_STEPS = 400  # 10 s of simulated time at ctrl_dt 0.025


def export(name: str, root: Path) -> Path:
    out = root / name
    if not (out / "anima-web.json").is_file():
        subprocess.run([sys.executable, "-m", "anima.cli", "export", str(REPO / "presets" / name),
                        "--web", str(out)], cwd=REPO, check=True,
                       env={**os.environ, "JAX_PLATFORMS": "cpu"})
    return out


def serve(root: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(root)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


def opened(browser, url: str):
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    t0 = time.perf_counter()
    page.goto(url)
    page.wait_for_function("window.__anima && (window.__anima.isReady || window.__anima.error !== null)",
                           timeout=180_000)
    error = page.evaluate("window.__anima.error")
    if error:
        raise SystemExit(f"{url}: the page did not start: {error}")
    return context, page, time.perf_counter() - t0


def measure(browser, origin: str, name: str, seconds: float) -> dict:
    context, page, load_s = opened(browser, f"{origin}/{name}/")
    time.sleep(WARMUP_S)
    c0 = page.evaluate("window.__anima.counters()")
    t0 = time.perf_counter()
    time.sleep(seconds)
    c1 = page.evaluate("window.__anima.counters()")
    wall = time.perf_counter() - t0
    dt = page.evaluate("window.__anima.manifest.ctrl_dt")
    context.close()
    real_time = (c1["steps"] - c0["steps"]) * dt / wall
    fps = (c1["frames"] - c0["frames"]) / wall

    context, page, _ = opened(browser, f"{origin}/{name}/?manual=1")
    t = page.evaluate("""(n) => { const t0 = performance.now();
        return window.__anima.step(n).then(() => (performance.now() - t0) / 1000); }""", FLAT_OUT_STEPS)
    context.close()
    return {"preset": name, "load_s": round(load_s, 2), "real_time_speed": round(real_time, 3),
            "fps": round(fps, 1), "flat_out_speed": round(FLAT_OUT_STEPS * dt / t, 2)}


def studio_figures(names: list[str], seconds: float) -> dict[str, dict]:
    """The studio's play socket per preset: simulated s per wall s and frames per second."""
    import asyncio
    import socket
    import urllib.request

    import websockets

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    origin = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as ws:
        proc = subprocess.Popen([sys.executable, "-m", "anima.cli", "studio", "--workspace", ws,
                                 "--port", str(port)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env={**os.environ, "JAX_PLATFORMS": "cpu"})
        try:
            for _ in range(600):
                try:
                    urllib.request.urlopen(origin + "/api", timeout=2)
                    break
                except OSError:
                    time.sleep(0.5)

            async def one(name: str) -> dict:
                async with websockets.connect(f"ws://127.0.0.1:{port}/ws/play/{name}",
                                              origin=origin, max_size=None) as sock:
                    frames = []
                    t_end = None
                    while t_end is None or time.perf_counter() < t_end:
                        msg = json.loads(await sock.recv())
                        if msg["type"] == "hello":
                            t_end = time.perf_counter() + WARMUP_S + seconds
                        elif msg["type"] == "frame" and time.perf_counter() > t_end - seconds:
                            frames.append((time.perf_counter(), msg["t"]))
                wall = frames[-1][0] - frames[0][0]
                # a frame's t is its episode's: a reset starts it again
                simulated = sum(max(0.0, b[1] - a[1]) for a, b in zip(frames, frames[1:]))
                return {"real_time_speed": round(simulated / wall, 3),
                        "fps": round((len(frames) - 1) / wall, 1)}

            return {name: asyncio.run(one(name)) for name in names}
        finally:
            proc.terminate()
            proc.wait(timeout=60)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--presets", nargs="+", default=["velocity-run", "squat", "hands"])
    ap.add_argument("--out", type=Path, default=None, help="exported folders (default: a temporary one)")
    ap.add_argument("--seconds", type=float, default=10.0, help="wall seconds measured in real time")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        for name in args.presets:
            export(name, root)
        server, origin = serve(root)
        rows = []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
            for name in args.presets:
                r = measure(browser, origin, name, args.seconds)
                rows.append(r)
                print(f"{name}: loads in {r['load_s']} s; real time: {r['real_time_speed']:.2f} simulated s "
                      f"per wall s at {r['fps']:.1f} frames drawn/s; flat out: {r['flat_out_speed']:.2f}x",
                      flush=True)
            browser.close()
        server.shutdown()
    for name, fig in studio_figures(args.presets, args.seconds).items():
        row = next(r for r in rows if r["preset"] == name)
        row["studio"] = fig
        print(f"{name} in the studio: {fig['real_time_speed']:.2f} simulated s per wall s at "
              f"{fig['fps']:.1f} frames streamed/s", flush=True)
    print(json.dumps({"cpus": os.cpu_count(), "chromium": CHROMIUM, "presets": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
