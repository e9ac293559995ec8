"""The workspace's specs (``specs/``) and ``POST /api/check``.

A spec is validated as ``anima check`` validates a file, its relative files resolved
from the folder it is (or would be) saved in, in the studio's checker thread
(:meth:`anima.studio.state.Studio.check`): never on the event loop.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from starlette.responses import JSONResponse
from starlette.routing import Route

from anima import spec as spec_lib
from anima.studio.routes.bodies import read_body, spec_from_body
from anima.studio.routes.errors import ApiError, invalid_fields
from anima.studio.state import studio_of
from anima.studio.workspace import SPEC_SUFFIXES, Invalid, Workspace


@contextlib.contextmanager
def existing_folder(path: Path):
    """``path`` exists inside the block (a spec's relative files, ``../poses/x.yaml``,
    resolve only from an existing folder); the folders made for it are removed after,
    if still empty."""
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


def saved_form(spec: spec_lib.Spec, base_dir: Path) -> str:
    """The YAML written for ``spec``: ``anima.spec.dump``, checked to load back equal."""
    text = spec_lib.dump(spec)
    try:
        again = spec_lib.loads(text, base_dir)
    except spec_lib.SpecError as err:
        raise ApiError(500, f"internal: the saved form does not load back: {err}") from None
    if again != spec:
        raise ApiError(500, "internal: the saved form does not load back to the same spec")
    return text


def existing_spec(request) -> Path:
    path = studio_of(request).spec_path(request.path_params["path"])
    if not path.is_file():
        raise ApiError(404, f"no spec {request.path_params['path']!r}")
    return path


async def specs_list(request):
    ws = studio_of(request).workspace
    return JSONResponse([{"path": p} for p in ws.list_files("specs", SPEC_SUFFIXES)])


def spec_file(ws: Workspace, path: Path) -> dict:
    """A spec file's text and, as it validates, its spec and report or why not."""
    out = {"path": ws.relative("specs", path), "yaml": path.read_text(encoding="utf-8")}
    try:
        spec = ws.load_spec_file(path)
    except Invalid as err:
        out["invalid"] = invalid_fields(err)
    else:
        out["spec"] = spec_lib.to_dict(spec)
        out["report"] = spec_lib.check_report(spec)
    return out


def save_spec(ws: Workspace, path: Path, body) -> tuple[dict, bool]:
    """Validate the body's spec and write its saved form at ``path``: the answer, and
    whether the file was there before."""
    with existing_folder(path.parent):  # a new sub-folder: its relative files resolve from it
        spec = spec_from_body(ws, body, path.parent)
        text = saved_form(spec, path.parent)
        existed = path.exists()
        ws.write_atomic(path, text)
    return {"path": ws.relative("specs", path), "yaml": text, "spec": spec_lib.to_dict(spec),
            "report": spec_lib.check_report(spec)}, existed


def check_body(ws: Workspace, body, base: Path) -> dict:
    """The check report of the body's spec, its relative files resolved from ``base``."""
    with existing_folder(base):
        spec = spec_from_body(ws, body, base)
    return spec_lib.check_report(spec)


async def spec_get(request):
    studio = studio_of(request)
    return JSONResponse(await studio.check(spec_file, studio.workspace, existing_spec(request)))


async def spec_put(request):
    studio = studio_of(request)
    path = studio.spec_path(request.path_params["path"])
    body = await read_body(request)
    out, existed = await studio.check(save_spec, studio.workspace, path, body)
    return JSONResponse(out, status_code=200 if existed else 201)


async def spec_delete(request):
    path = existing_spec(request)
    path.unlink()
    return JSONResponse({"deleted": studio_of(request).workspace.relative("specs", path)})


async def check(request):
    studio = studio_of(request)
    body = await read_body(request)
    base = studio.workspace.area("specs")
    if request.query_params.get("path"):  # relative files as a spec saved there sees them
        base = studio.spec_path(request.query_params["path"]).parent
    return JSONResponse(await studio.check(check_body, studio.workspace, body, base))


routes = [
    Route("/api/specs", specs_list),
    Route("/api/specs/{path:path}", spec_get, methods=["GET"]),
    Route("/api/specs/{path:path}", spec_put, methods=["PUT"]),
    Route("/api/specs/{path:path}", spec_delete, methods=["DELETE"]),
    Route("/api/check", check, methods=["POST"]),
]
