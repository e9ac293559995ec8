"""The bundled presets: read-only specs, listed, read and copied into ``specs/``."""

from __future__ import annotations

from pathlib import Path

from starlette.responses import JSONResponse
from starlette.routing import Route

from anima import spec as spec_lib
from anima.studio.routes.bodies import read_body
from anima.studio.routes.errors import ApiError
from anima.studio.state import studio_of


async def presets_list(request):
    studio = studio_of(request)
    trained = studio.trained_preset_names()
    return JSONResponse([{"name": n, "readonly": True, "trained": n in trained}
                         for n in studio.preset_names()])


def preset_file(path: Path) -> dict:
    """A preset's text and, as it validates, its spec and report or why not."""
    out = {"name": path.stem, "readonly": True, "yaml": path.read_text(encoding="utf-8")}
    try:
        spec = spec_lib.load(path)
    except spec_lib.SpecError as err:
        out["invalid"] = {"error": str(err), "path": err.path, "rule": err.rule}
    else:
        out["spec"] = spec_lib.to_dict(spec)
        out["report"] = spec_lib.check_report(spec)
    return out


async def preset_get(request):
    studio = studio_of(request)
    return JSONResponse(await studio.check(preset_file,
                                           studio.preset_path(request.path_params["name"])))


async def preset_copy(request):
    studio = studio_of(request)
    source = studio.preset_path(request.path_params["name"])
    body = await read_body(request)
    options = body if isinstance(body, dict) else {}
    dest = options.get("path") or f"{source.stem}.yaml"
    target = studio.spec_path(dest)
    if target.exists() and not options.get("overwrite"):
        raise ApiError(409, f"specs/{dest} exists (send overwrite: true to replace it)")
    studio.workspace.write_atomic(target, source.read_text(encoding="utf-8"))
    return JSONResponse({"path": studio.workspace.relative("specs", target)}, status_code=201)


routes = [
    Route("/api/presets", presets_list),
    Route("/api/presets/{name}", preset_get),
    Route("/api/presets/{name}/copy", preset_copy, methods=["POST"]),
]
