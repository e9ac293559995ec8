"""Training runs (``runs/NAME``): list, start, stop, their metrics over HTTP and a
WebSocket, and a run's web export as a zip."""

from __future__ import annotations

import asyncio
import dataclasses
import shutil
import tempfile
from pathlib import Path

from starlette.background import BackgroundTask
from starlette.responses import FileResponse, JSONResponse
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from anima.studio.routes.bodies import read_body
from anima.studio.routes.errors import ApiError
from anima.studio.routes.play import playable_run
from anima.studio.runs import Busy, MetricsReader, read_rows
from anima.studio.state import Studio, studio_of
from anima.studio.workspace import PathRefused

POLL_S = 0.25  # metrics socket: how often the file is looked at
START_KEYS = ("spec", "preset", "name", "steps", "resume")


@dataclasses.dataclass(frozen=True)
class StartRequest:
    """The body of ``POST /api/runs``, its types checked."""

    name: str
    steps: int | None
    resume: bool
    spec: str | None    # a path inside specs/
    preset: str | None  # a preset's name

    @classmethod
    def parse(cls, body) -> StartRequest:
        if not isinstance(body, dict):
            raise ApiError(400, "body must be a JSON object {spec | preset, name, steps?, resume?}")
        unknown = sorted(set(body) - set(START_KEYS))
        if unknown:
            raise ApiError(400, f"unknown key(s) {', '.join(unknown)} (known: {', '.join(START_KEYS)})")
        name, steps, resume = body.get("name"), body.get("steps"), body.get("resume", False)
        spec, preset = body.get("spec"), body.get("preset")
        if not isinstance(name, str):
            raise ApiError(400, "name: required, a string")
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps <= 0):
            raise ApiError(400, f"steps: must be a positive whole number (got {steps!r})")
        if not isinstance(resume, bool):
            raise ApiError(400, "resume: must be true or false")
        if spec is not None and preset is not None:
            raise ApiError(400, "give spec or preset, not both")
        if spec is not None and not isinstance(spec, str):
            raise ApiError(400, "spec: a path inside specs/")
        if preset is not None and not isinstance(preset, str):
            raise ApiError(400, "preset: a preset name")
        return cls(name, steps, resume, spec, preset)


def spec_to_train(studio: Studio, req: StartRequest, run_dir: Path) -> Path:
    """The spec file the trainer gets: a workspace spec, a preset, or (resuming) the
    run's own ``spec.yaml``; validated here so that a bad one is a 422, not a failed run."""
    if req.spec is not None:
        path = studio.spec_path(req.spec)
        if not path.is_file():
            raise ApiError(404, f"no spec {req.spec!r}")
    elif req.preset is not None:
        path = studio.preset_path(req.preset)
    elif req.resume and (run_dir / "spec.yaml").is_file():
        path = run_dir / "spec.yaml"
    else:
        raise ApiError(400, "spec: required (a path inside specs/), or preset")
    studio.workspace.load_spec_file(path)
    return path


def check_can_start(studio: Studio, req: StartRequest, run_dir: Path) -> None:
    """409 unless the run may start: not running, new (or resumed), a run to resume. The
    trainer's own rules decide (``anima.train.rundir``): a folder holding only a dead
    run's lock and temporary files is new; a resumed run killed before its first
    checkpoint starts over."""
    from anima.errors import UsageError
    from anima.train import rundir

    if studio.runs.status(req.name) == "running":
        raise ApiError(409, f"run {req.name!r} is already running")
    try:
        (rundir.check_resumable if req.resume else rundir.check_fresh)(run_dir)
    except UsageError:
        raise ApiError(409, f"run {req.name!r} has nothing to resume" if req.resume else
                       f"run {req.name!r} exists (send resume: true to continue it)") from None


def since_of(query) -> int:
    """The ``since`` query parameter: a row index, 0 by default."""
    try:
        since = int(query.get("since", "0"))
    except ValueError:
        raise ApiError(400, "since: must be a whole number") from None
    if since < 0:
        raise ApiError(400, "since: must be >= 0")
    return since


async def runs_list(request):
    studio = studio_of(request)
    return JSONResponse(await asyncio.to_thread(
        lambda: [studio.runs.info(n) for n in studio.run_names()]))


async def run_get(request):
    studio = studio_of(request)
    d = studio.existing_run_dir(request.path_params["name"])
    out = await asyncio.to_thread(studio.runs.info, d.name)
    out["log_tail"] = studio.runs.log_tail(d.name)
    return JSONResponse(out)


async def run_start(request):
    studio = studio_of(request)
    req = StartRequest.parse(await read_body(request))
    run_dir = studio.run_dir(req.name)
    if run_dir.is_dir():  # 400 before anything in it is read: no link in it may lead out
        studio.existing_run_dir(req.name)
    spec_path = await studio.check(spec_to_train, studio, req, run_dir)
    check_can_start(studio, req, run_dir)
    try:
        out = await asyncio.to_thread(studio.runs.start, req.name, spec_path, req.steps, req.resume)
    except Busy as err:
        raise ApiError(429, str(err)) from None
    except RuntimeError as err:
        raise ApiError(409, str(err)) from None
    return JSONResponse(out, status_code=202)


async def run_stop(request):
    """202 while the trainer is running (it has its one SIGINT: asking again sends no
    other), 409 once it is not."""
    studio = studio_of(request)
    d = studio.existing_run_dir(request.path_params["name"])
    if not studio.runs.stop(d.name):
        raise ApiError(409, f"run {d.name!r} is not running")
    return JSONResponse({"name": d.name, "status": "stopping", "signal": "SIGINT"}, status_code=202)


async def run_metrics(request):
    studio = studio_of(request)
    d = studio.existing_run_dir(request.path_params["name"])
    since = since_of(request.query_params)
    rows, n = await asyncio.to_thread(read_rows, d / "metrics.jsonl", since)
    return JSONResponse({"rows": rows, "since": since, "next": n, "status": studio.runs.status(d.name)})


def web_export_zip(studio: Studio, name: str, run_dir: Path) -> tuple[Path, Path]:
    """(temporary folder, zip in it) of the run's web export (``anima export --web``), built
    in a hidden folder of the workspace; the caller removes the folder."""
    from anima import web_export
    from anima.errors import UsageError

    tmp = Path(tempfile.mkdtemp(prefix=".web-export-", dir=studio.workspace.root))
    try:
        folder = web_export.export_web(run_dir, tmp / f"{name}-web")
        archive = shutil.make_archive(str(tmp / name), "zip", root_dir=tmp, base_dir=folder.name)
    except UsageError as err:  # a run without a checkpoint, a label the page cannot feed
        shutil.rmtree(tmp, ignore_errors=True)
        raise ApiError(409, str(err)) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp, Path(archive)


async def run_web_export(request):
    """The run's policy as a static web page (a zip of ``anima export --web``'s folder)."""
    from anima import web_export
    from anima.errors import UsageError

    studio = studio_of(request)
    name = request.path_params["name"]
    run_dir, _ = await asyncio.to_thread(playable_run, studio, name)
    try:
        web_export.check_page()
    except UsageError as err:
        raise ApiError(404, str(err)) from None
    tmp, archive = await asyncio.to_thread(web_export_zip, studio, name, run_dir)
    return FileResponse(archive, media_type="application/zip", filename=f"{name}-web.zip",
                        background=BackgroundTask(shutil.rmtree, tmp, True))


async def refuse_messages(socket: WebSocket) -> None:
    """Until the client leaves: answer anything it sends with an error (never drop it)."""
    while True:
        msg = await socket.receive()
        if msg["type"] == "websocket.disconnect":
            return
        await socket.send_json({"type": "error", "error": "this socket takes no messages"})


async def send_metrics(socket: WebSocket, studio: Studio, name: str, reader: MetricsReader,
                       until: asyncio.Task) -> None:
    """Every POLL_S until ``until`` is done: the new rows, and the status when it changes."""
    status = None
    while not until.done():
        rows, reset = await asyncio.to_thread(reader.poll)
        if rows or reset:
            await socket.send_json({"type": "metrics", "rows": rows, "reset": reset,
                                    "next": reader.count})
        now = studio.runs.status(name)
        if now != status:
            status = now
            await socket.send_json({"type": "status", "status": status})
        await asyncio.wait({until}, timeout=POLL_S)


async def ws_metrics(socket: WebSocket):
    """The metrics of an existing run as they are written; anything else is an error
    frame, then the socket closes (1008)."""
    await socket.accept()
    studio = studio_of(socket)
    try:
        d = studio.existing_run_dir(socket.path_params["name"])
        since = since_of(socket.query_params)
    except (PathRefused, ApiError) as err:
        await socket.send_json({"type": "error", "error": str(err)})
        await socket.close(code=1008)
        return
    listener = asyncio.create_task(refuse_messages(socket))
    try:
        await send_metrics(socket, studio, d.name, MetricsReader(d / "metrics.jsonl", since), listener)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        listener.cancel()


routes = [
    Route("/api/runs", runs_list, methods=["GET"]),
    Route("/api/runs", run_start, methods=["POST"]),
    Route("/api/runs/{name}", run_get),
    Route("/api/runs/{name}/stop", run_stop, methods=["POST"]),
    Route("/api/runs/{name}/metrics", run_metrics),
    Route("/api/runs/{name}/web-export.zip", run_web_export),
    WebSocketRoute("/ws/runs/{name}/metrics", ws_metrics),
]
