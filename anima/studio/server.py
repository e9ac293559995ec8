"""The studio's ASGI app (Starlette): the JSON API, the WebSockets, the static page.

See docs/studio.md for the API. Errors are JSON ``{"error": "one line"}``
(plus ``path`` and ``rule`` for a spec or pose that breaks a rule): 400 for a
refused path or a malformed request, 404 for a missing thing, 409 for a
conflict (a run already running or already there), 422 for content that
breaks a rule.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from pathlib import Path

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, JSONResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from anima import spec as spec_lib
from anima.studio import play as play_lib
from anima.studio.runs import MetricsReader, Runs, read_rows
from anima.studio.workspace import (
    SPEC_SUFFIXES, Invalid, PathRefused, Workspace, check_name, presets_dir, trained_presets,
    validate_pose)

STATIC = Path(__file__).parent / "static"
MAX_BODY = 1024 * 1024     # bytes of one request body
POLL_S = 0.25              # metrics socket: how often the file is looked at
PAUSED_FRAME_S = 0.1       # play socket: frame interval while paused

# Served at / when the page is not built (anima/studio/static/ is the Vite build of
# anima/studio/web/: `make web`).
FALLBACK_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Anima studio</title>
<style>body { font-family: system-ui, sans-serif; max-width: 46rem; margin: 2rem auto;
padding: 0 1rem; color: #222; } code { background: #f3f3f3; padding: 0 .2rem; }</style>
</head><body><h1>Anima studio</h1>
<p id="status">The studio page is not built. Build it with <code>make web</code> (or
<code>npm --prefix anima/studio/web ci &amp;&amp; npm --prefix anima/studio/web run build</code>)
and reload. The server and its API work without it: <a href="/api">GET /api</a> lists the
routes, <code>docs/studio.md</code> documents them.</p>
</body></html>
"""


class ApiError(Exception):
    def __init__(self, status: int, error: str, **extra):
        self.status, self.error, self.extra = status, error, extra


def _error(status: int, error: str, **extra) -> JSONResponse:
    return JSONResponse({"error": error, **extra}, status_code=status)


def _invalid(err: Invalid) -> JSONResponse:
    return _error(422, str(err), path=err.path, rule=err.rule)


async def _body(request: Request):
    """The request body: a JSON value, or ("yaml", text) for a YAML or plain text body."""
    raw = await request.body()
    if len(raw) > MAX_BODY:
        raise ApiError(413, f"request body too large: {len(raw)} bytes (at most {MAX_BODY})")
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ApiError(400, "request body must be UTF-8") from None
    if "\x00" in text:
        raise ApiError(400, "request body: NUL bytes are not allowed")
    if ctype in ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml", "text/plain"):
        return ("yaml", text)
    try:
        return json.loads(text) if text.strip() else None
    except ValueError:
        raise ApiError(400, "request body is not valid JSON (send YAML as Content-Type: "
                            "application/yaml)") from None


def _spec_from_body(ws: Workspace, body, base_dir: Path) -> spec_lib.Spec:
    if isinstance(body, tuple):
        return ws.validate_text(body[1], base_dir)
    return ws.validate(body, base_dir)


@contextlib.contextmanager
def _folder(path: Path):
    """``path`` exists inside the block (a spec's relative files, ``../poses/x.yaml``, resolve
    only from an existing folder); the folders made for it are removed after, if still empty."""
    made = []
    p = path
    while not p.exists():
        made.append(p)
        p = p.parent
    for d in reversed(made):
        d.mkdir()
    try:
        yield
    finally:
        for d in made:
            with contextlib.suppress(OSError):
                d.rmdir()


def _report(spec) -> dict:
    return spec_lib.check_report(spec)


def _character_json(char) -> dict:
    pairs = {}
    for pair, (left, right) in char.limb_pairs.items():
        pairs[pair] = {"left": left, "right": right}
    return {
        "name": char.name,
        "root": char.root,
        "bodies": list(char.bodies),
        "joints": [{"name": j.name, "dofs": [d.name for d in j.dofs], "torque_limit": j.torque_limit}
                   for j in char.joints],
        "dofs": [{"name": d.name, "joint": j.name, "axis": list(d.axis), "range_deg": list(d.range_deg),
                  "mirror": d.mirror} for j in char.joints for d in j.dofs],
        "limb_pairs": pairs,
        "ground_ok": sorted(char.ground_ok),
        "roles": dict(char.roles),
        "poses": {k: dict(v) for k, v in char.poses.items()},
    }


class _Static:
    """The built page's files (StaticFiles over STATIC); 404 while it is not built."""

    def __init__(self):
        self.files: StaticFiles | None = None

    async def __call__(self, scope, receive, send):
        if not STATIC.is_dir():
            raise HTTPException(404, "not found (the studio page is not built: make web)")
        if self.files is None or Path(self.files.directory) != STATIC:
            self.files = StaticFiles(directory=STATIC, html=True)
        await self.files(scope, receive, send)


class SameOrigin:
    """Refuse (403) a request or WebSocket whose ``Origin`` is another site than its ``Host``
    (a page elsewhere driving the studio from the user's browser), and, with
    ``allowed_hosts``, any ``Host`` not in it (DNS rebinding). Requests without an
    Origin (curl, scripts, the test client) pass."""

    def __init__(self, app, allowed_hosts=None):
        import os

        self.app = app
        self.allowed = None if allowed_hosts is None else {h.lower() for h in allowed_hosts}
        # more origins allowed, e.g. a front-end dev server: ANIMA_STUDIO_ORIGINS=http://localhost:5173
        self.origins = {o.strip().lower().rstrip("/") for o in
                        os.environ.get("ANIMA_STUDIO_ORIGINS", "").split(",") if o.strip()}

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        origin = headers.get("origin")
        why = None
        hostname = host.rsplit(":", 1)[0] if not host.endswith("]") else host
        if self.allowed is not None and hostname.lower() not in self.allowed:
            why = f"host {host!r} is not served here"
        elif origin is not None and origin.lower().rstrip("/") in self.origins:
            pass
        elif origin is not None and origin != "null":
            from urllib.parse import urlsplit

            if urlsplit(origin).netloc.lower() != host.lower():
                why = f"cross-origin request from {origin!r} refused"
        elif origin == "null":
            why = "cross-origin request from an opaque origin refused"
        if why is None:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": why})
            return
        await JSONResponse({"error": why}, status_code=403)(scope, receive, send)


def create_app(workspace: Path | str, allowed_hosts=None) -> Starlette:
    """The studio app over ``workspace``; ``allowed_hosts`` (e.g. 127.0.0.1, localhost):
    the Host names accepted (None: any)."""
    ws = Workspace(workspace)
    presets = presets_dir()
    ws.add_trained_presets(presets)  # shipped policies are ready to play in a new workspace
    runs = Runs(ws.area("runs"))

    def preset_path(name: str) -> Path:
        check_name(name, "preset")
        base = name[:-5] if name.endswith(".yaml") else name
        p = presets / f"{base}.yaml"
        if not p.is_file():
            raise ApiError(404, f"no preset {base!r} (presets: {', '.join(preset_names())})")
        return p

    def preset_names() -> list[str]:
        return sorted(p.stem for p in presets.glob("*.yaml")) if presets.is_dir() else []

    def run_dir(name: str) -> Path:
        check_name(name, "run name")
        return ws.resolve("runs", name)

    # -- reference data ---------------------------------------------------------

    async def labels(request):
        from anima import labels

        return JSONResponse([{"name": l.name, "kind": l.kind, "unit": l.unit,
                              "description": l.description} for l in labels.REGISTRY.values()])

    def _named_character(request):
        from anima import characters

        name = request.query_params.get("name", "walker")
        try:
            return characters.get(name)
        except KeyError:
            raise ApiError(404, f"no character {name!r} (characters: "
                                f"{', '.join(characters.CHARACTERS)})") from None

    async def character(request):
        return JSONResponse(_character_json(_named_character(request)))

    async def character_geoms(request):
        char = _named_character(request)

        def describe():
            import mujoco
            from anima.physics.model import build

            model, layout = build(char, pose_deg=char.poses.get("stand"))
            data = mujoco.MjData(model)
            data.qpos[:] = layout.qpos0
            mujoco.mj_forward(model, data)
            return {"geoms": play_lib.geoms(model, data), "bodies": list(char.bodies)}
        return JSONResponse(await asyncio.to_thread(describe))

    async def character_fk(request):
        char = _named_character(request)
        body = await _body(request)
        if isinstance(body, dict) and isinstance(body.get("pose"), dict):
            body = body["pose"]
        if body is None:
            body = {}
        try:
            pose = validate_pose(body, char)
        except Invalid as err:
            return _invalid(err)

        def kinematics():
            import mujoco
            from anima.physics.model import build

            model, layout = build(char, pose_deg=pose)  # placed standing on the ground
            data = mujoco.MjData(model)
            data.qpos[:] = layout.qpos0
            mujoco.mj_kinematics(model, data)
            return {name: [float(x) for x in (*data.xpos[b], *data.xquat[b])]
                    for name, b in zip(char.bodies, layout.body_ids)}
        return JSONResponse({"bodies": await asyncio.to_thread(kinematics)})

    async def scenes_list(request):
        import anima.scenes as scenes

        return JSONResponse({name: dict(opts) for name, opts in scenes.SCENES.items()})

    async def characters_list(request):
        from anima import characters

        return JSONResponse(sorted(characters.CHARACTERS))

    # -- presets ------------------------------------------------------------------

    async def presets_list(request):
        trained = {d.name for d in trained_presets(presets)}
        return JSONResponse([{"name": n, "readonly": True, "trained": n in trained}
                             for n in preset_names()])

    async def preset_get(request):
        p = preset_path(request.path_params["name"])
        text = p.read_text(encoding="utf-8")
        out = {"name": p.stem, "readonly": True, "yaml": text}
        try:
            spec = spec_lib.load(p)
            out["spec"] = spec_lib.to_dict(spec)
            out["report"] = _report(spec)
        except spec_lib.SpecError as err:
            out["invalid"] = {"error": str(err), "path": err.path, "rule": err.rule}
        return JSONResponse(out)

    async def preset_copy(request):
        p = preset_path(request.path_params["name"])
        body = await _body(request)
        dest = (body or {}).get("path") if isinstance(body, dict) else None
        dest = dest or f"{p.stem}.yaml"
        target = ws.resolve("specs", dest, suffixes=SPEC_SUFFIXES)
        if target.exists() and not (isinstance(body, dict) and body.get("overwrite")):
            raise ApiError(409, f"specs/{dest} exists (send overwrite: true to replace it)")
        ws.write_atomic(target, p.read_text(encoding="utf-8"))
        return JSONResponse({"path": ws.relative("specs", target)}, status_code=201)

    # -- specs --------------------------------------------------------------------

    async def specs_list(request):
        return JSONResponse([{"path": p} for p in ws.list_files("specs", SPEC_SUFFIXES)])

    async def spec_get(request):
        path = ws.resolve("specs", request.path_params["path"], suffixes=SPEC_SUFFIXES)
        if not path.is_file():
            raise ApiError(404, f"no spec {request.path_params['path']!r}")
        text = path.read_text(encoding="utf-8")
        out = {"path": ws.relative("specs", path), "yaml": text}
        try:
            spec = ws.load_spec_file(path)
            out["spec"] = spec_lib.to_dict(spec)
            out["report"] = _report(spec)
        except Invalid as err:
            out["invalid"] = {"error": str(err), "path": err.path, "rule": err.rule}
        return JSONResponse(out)

    async def spec_put(request):
        path = ws.resolve("specs", request.path_params["path"], suffixes=SPEC_SUFFIXES)
        body = await _body(request)
        with _folder(path.parent):  # a new sub-folder: its relative files resolve from it
            try:
                spec = _spec_from_body(ws, body, path.parent)
            except Invalid as err:
                return _invalid(err)
            text = spec_lib.dump(spec)
            try:  # what is written must load back to the same spec (anima check accepts it)
                again = spec_lib.loads(text, path.parent)
            except spec_lib.SpecError as err:
                raise ApiError(500, f"internal: the saved form does not load back: {err}") from None
            if again != spec:
                raise ApiError(500, "internal: the saved form does not load back to the same spec")
            existed = path.exists()
            ws.write_atomic(path, text)
        return JSONResponse({"path": ws.relative("specs", path), "yaml": text,
                             "spec": spec_lib.to_dict(spec), "report": _report(spec)},
                            status_code=200 if existed else 201)

    async def spec_delete(request):
        path = ws.resolve("specs", request.path_params["path"], suffixes=SPEC_SUFFIXES)
        if not path.is_file():
            raise ApiError(404, f"no spec {request.path_params['path']!r}")
        path.unlink()
        return JSONResponse({"deleted": ws.relative("specs", path)})

    async def check(request):
        body = await _body(request)
        base = ws.area("specs")
        if request.query_params.get("path"):  # relative files as a spec saved there sees them
            base = ws.resolve("specs", request.query_params["path"], suffixes=SPEC_SUFFIXES).parent
        try:
            with _folder(base):
                spec = _spec_from_body(ws, body, base)
        except Invalid as err:
            return _invalid(err)
        return JSONResponse(_report(spec))

    # -- poses ----------------------------------------------------------------------

    def _char(request):
        from anima import characters

        name = request.query_params.get("character", "walker")
        try:
            return characters.get(name)
        except KeyError:
            raise ApiError(404, f"no character {name!r}") from None

    async def poses_list(request):
        char = _char(request)
        return JSONResponse({"builtin": {k: dict(v) for k, v in char.poses.items()},
                             "saved": ws.saved_poses(), "library": f"poses/{'_library.yaml'}"})

    async def pose_get(request):
        name = request.path_params["name"]
        path = ws.pose_path(name)
        char = _char(request)
        if path.is_file():
            saved = ws.saved_poses().get(name)
            return JSONResponse({"name": name, "builtin": False, "pose": saved})
        if name in char.poses:
            return JSONResponse({"name": name, "builtin": True, "pose": dict(char.poses[name])})
        raise ApiError(404, f"no pose {name!r}")

    async def pose_put(request):
        name = request.path_params["name"]
        path = ws.pose_path(name)
        char = _char(request)
        body = await _body(request)
        if isinstance(body, dict) and "pose" in body and isinstance(body["pose"], dict):
            body = body["pose"]
        try:
            pose = validate_pose(body, char)
        except Invalid as err:
            return _invalid(err)
        existed = path.exists()
        ws.save_pose(name, pose)
        return JSONResponse({"name": name, "pose": pose}, status_code=200 if existed else 201)

    # -- runs -------------------------------------------------------------------------

    async def runs_list(request):
        return JSONResponse([runs.info(n) for n in runs.names()])

    async def run_get(request):
        d = run_dir(request.path_params["name"])
        if not d.is_dir():
            raise ApiError(404, f"no run {request.path_params['name']!r}")
        out = runs.info(d.name)
        out["log_tail"] = runs.log_tail(d.name)
        return JSONResponse(out)

    async def run_start(request):
        body = await _body(request)
        if not isinstance(body, dict):
            raise ApiError(400, "body must be a JSON object {spec | preset, name, steps?, resume?}")
        unknown = sorted(set(body) - {"spec", "preset", "name", "steps", "resume"})
        if unknown:
            raise ApiError(400, f"unknown key(s) {', '.join(unknown)} (known: spec, preset, name, "
                                "steps, resume)")
        name = body.get("name")
        if not isinstance(name, str):
            raise ApiError(400, "name: required, a string")
        d = run_dir(name)
        steps = body.get("steps")
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps <= 0):
            raise ApiError(400, f"steps: must be a positive whole number (got {steps!r})")
        resume = body.get("resume", False)
        if not isinstance(resume, bool):
            raise ApiError(400, "resume: must be true or false")
        if body.get("spec") is not None and body.get("preset") is not None:
            raise ApiError(400, "give spec or preset, not both")
        if body.get("spec") is not None:
            if not isinstance(body["spec"], str):
                raise ApiError(400, "spec: a path inside specs/")
            spec_path = ws.resolve("specs", body["spec"], suffixes=SPEC_SUFFIXES)
            if not spec_path.is_file():
                raise ApiError(404, f"no spec {body['spec']!r}")
        elif body.get("preset") is not None:
            if not isinstance(body["preset"], str):
                raise ApiError(400, "preset: a preset name")
            spec_path = preset_path(body["preset"])
        elif resume and (d / "spec.yaml").is_file():
            spec_path = d / "spec.yaml"
        else:
            raise ApiError(400, "spec: required (a path inside specs/), or preset")
        try:
            ws.load_spec_file(spec_path)
        except Invalid as err:
            return _invalid(err)
        if runs.status(name) == "running":
            raise ApiError(409, f"run {name!r} is already running")
        if d.exists() and any(d.iterdir()) and not resume:
            raise ApiError(409, f"run {name!r} exists (send resume: true to continue it)")
        if resume and not (d / "checkpoints").is_dir():
            raise ApiError(409, f"run {name!r} has no checkpoint to resume from")
        try:
            out = await asyncio.to_thread(runs.start, name, spec_path, steps, resume)
        except RuntimeError as err:
            raise ApiError(409, str(err)) from None
        return JSONResponse(out, status_code=202)

    async def run_stop(request):
        d = run_dir(request.path_params["name"])
        if not d.is_dir():
            raise ApiError(404, f"no run {request.path_params['name']!r}")
        if not runs.stop(d.name):
            raise ApiError(409, f"run {d.name!r} is not running")
        return JSONResponse({"name": d.name, "status": "stopping", "signal": "SIGINT"}, status_code=202)

    async def run_metrics(request):
        d = run_dir(request.path_params["name"])
        if not d.is_dir():
            raise ApiError(404, f"no run {request.path_params['name']!r}")
        try:
            since = int(request.query_params.get("since", "0"))
        except ValueError:
            raise ApiError(400, "since: must be a whole number") from None
        if since < 0:
            raise ApiError(400, "since: must be >= 0")
        rows, n = await asyncio.to_thread(read_rows, d / "metrics.jsonl", since)
        return JSONResponse({"rows": rows, "since": since, "next": n, "status": runs.status(d.name)})

    async def play_geoms(request):
        d = run_dir(request.path_params["run"])
        if not (d / "spec.yaml").is_file():
            raise ApiError(404, f"no run {request.path_params['run']!r} with a spec.yaml")
        try:
            spec = ws.load_spec_file(d / "spec.yaml")
        except Invalid as err:
            return _invalid(err)

        def describe():
            from anima.physics.model import build

            class _E:  # what model_description reads
                pass
            e = _E()
            char = spec.character_desc
            e.model, e.layout = build(char, scene=spec.scene.type, scene_options=spec.scene.options,
                                      pose_deg=spec.initial_pose, locks=spec.locks,
                                      sim_dt=spec.physics.sim_dt)
            e.spec = spec
            return play_lib.model_description(e)
        return JSONResponse(await asyncio.to_thread(describe))

    # -- sockets ------------------------------------------------------------------------

    async def ws_metrics(socket: WebSocket):
        await socket.accept()
        try:
            d = run_dir(socket.path_params["name"])
            since = int(socket.query_params.get("since", "0"))
        except (PathRefused, ValueError) as err:
            await socket.send_json({"type": "error", "error": str(err)})
            await socket.close(code=1008)
            return
        reader = MetricsReader(d / "metrics.jsonl", since)
        status = None

        async def incoming():  # the client may send anything; answer, never drop
            while True:
                msg = await socket.receive()
                if msg["type"] == "websocket.disconnect":
                    return
                await socket.send_json({"type": "error", "error": "this socket takes no messages"})

        listener = asyncio.create_task(incoming())
        try:
            while not listener.done():
                rows, reset = await asyncio.to_thread(reader.poll)
                if rows or reset:
                    await socket.send_json({"type": "metrics", "rows": rows, "reset": reset,
                                            "next": reader.count})
                now = runs.status(d.name)
                if now != status:
                    status = now
                    await socket.send_json({"type": "status", "status": status})
                await asyncio.wait({listener}, timeout=POLL_S)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            listener.cancel()

    async def ws_play(socket: WebSocket):
        await socket.accept()
        send_lock = asyncio.Lock()

        async def send(obj):
            async with send_lock:
                await socket.send_json(obj)

        try:
            d = run_dir(socket.path_params["run"])
            pol = await asyncio.to_thread(play_lib.policy_for, d)
            session = await asyncio.to_thread(play_lib.PlaySession, pol)
        except (PathRefused, Exception) as err:  # a bad run: say why, then close
            from anima.errors import UsageError

            msg = str(err) if isinstance(err, (PathRefused, UsageError, FileNotFoundError)) \
                else f"{type(err).__name__}: {err}"
            await socket.send_json({"type": "error", "error": msg.splitlines()[0] if msg else "error"})
            await socket.close(code=1008)
            return
        await send(await asyncio.to_thread(session.hello))

        async def stepper():
            start = time.perf_counter()
            k = 0
            while True:
                try:
                    frame = await asyncio.to_thread(session.advance)
                except Exception as err:  # the simulation broke: say so, keep the socket
                    await send({"type": "error", "error": f"simulation: {type(err).__name__}: {err}"})
                    await asyncio.sleep(1.0)
                    continue
                await send(frame)
                if session.paused:
                    await asyncio.sleep(PAUSED_FRAME_S)
                    start, k = time.perf_counter(), 0
                    continue
                k += 1
                ahead = start + k * session.dt - time.perf_counter()
                if ahead > 0:
                    await asyncio.sleep(ahead)
                elif ahead < -0.5:  # fell far behind (a slow machine): do not race to catch up
                    start, k = time.perf_counter(), 0
                else:
                    await asyncio.sleep(0)

        task = asyncio.create_task(stepper())
        try:
            while True:
                msg = await socket.receive()
                if msg["type"] == "websocket.disconnect":
                    break
                raw = msg.get("text") if msg.get("text") is not None else msg.get("bytes")
                try:
                    parsed = play_lib.parse_message(raw if raw is not None else "")
                    session.submit(parsed)
                except play_lib.BadMessage as err:
                    await send({"type": "error", "error": str(err)})
                    continue
                await send({"type": "ack", "of": parsed.type})
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
            await asyncio.to_thread(session.close)

    # -- static ---------------------------------------------------------------------------

    async def index(request):
        if (STATIC / "index.html").is_file():
            return FileResponse(STATIC / "index.html")
        return HTMLResponse(FALLBACK_PAGE)  # the page is not built (make web)

    async def api_index(request):
        return JSONResponse({"workspace": str(ws.root), "docs": "docs/studio.md", "routes": [
            f"{' '.join(sorted(r.methods - {'HEAD'})) if getattr(r, 'methods', None) else 'WS'} {r.path}"
            for r in routes if r.path.startswith(("/api", "/ws"))]})

    routes = [
        Route("/", index),
        Route("/index.html", index),
        Route("/api", api_index),
        Route("/api/labels", labels),
        Route("/api/characters", characters_list),
        Route("/api/scenes", scenes_list),
        Route("/api/character", character),
        Route("/api/character/geoms", character_geoms),
        Route("/api/character/fk", character_fk, methods=["POST"]),
        Route("/api/presets", presets_list),
        Route("/api/presets/{name}", preset_get),
        Route("/api/presets/{name}/copy", preset_copy, methods=["POST"]),
        Route("/api/specs", specs_list),
        Route("/api/specs/{path:path}", spec_get, methods=["GET"]),
        Route("/api/specs/{path:path}", spec_put, methods=["PUT"]),
        Route("/api/specs/{path:path}", spec_delete, methods=["DELETE"]),
        Route("/api/check", check, methods=["POST"]),
        Route("/api/poses", poses_list),
        Route("/api/poses/{name}", pose_get, methods=["GET"]),
        Route("/api/poses/{name}", pose_put, methods=["PUT"]),
        Route("/api/runs", runs_list, methods=["GET"]),
        Route("/api/runs", run_start, methods=["POST"]),
        Route("/api/runs/{name}", run_get),
        Route("/api/runs/{name}/stop", run_stop, methods=["POST"]),
        Route("/api/runs/{name}/metrics", run_metrics),
        Route("/api/play/{run}/geoms", play_geoms),
        WebSocketRoute("/ws/runs/{name}/metrics", ws_metrics),
        WebSocketRoute("/ws/play/{run}", ws_play),
        Mount("/", _Static(), name="static"),
    ]

    async def on_api_error(request, exc: ApiError):
        return _error(exc.status, exc.error, **exc.extra)

    async def on_refused(request, exc: PathRefused):
        return _error(400, str(exc), rule=str(exc))

    async def on_http(request, exc: HTTPException):
        return _error(exc.status_code, exc.detail or "error")

    async def on_os_error(request, exc: OSError):  # e.g. a file where a folder must go
        return _error(409, f"could not write or read in the workspace: {exc.strerror or exc}")

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await asyncio.to_thread(runs.shutdown)

    app = Starlette(routes=routes, lifespan=lifespan, exception_handlers={
        ApiError: on_api_error, PathRefused: on_refused, HTTPException: on_http,
        OSError: on_os_error})
    app.add_middleware(SameOrigin, allowed_hosts=allowed_hosts)
    app.state.workspace = ws
    app.state.runs = runs
    return app
