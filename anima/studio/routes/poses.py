"""Poses: the character's built-in ones and those saved in ``poses/`` (``?character=``)."""

from __future__ import annotations

from starlette.responses import JSONResponse
from starlette.routing import Route

from anima.studio.routes.bodies import read_pose_body
from anima.studio.routes.errors import ApiError
from anima.studio.routes.reference import character_named
from anima.studio.state import studio_of
from anima.studio.workspace import POSE_LIBRARY, validate_pose


async def poses_list(request):
    char = character_named(request, "character")
    return JSONResponse({"builtin": {k: dict(v) for k, v in char.poses.items()},
                         "saved": studio_of(request).workspace.saved_poses(),
                         "library": f"poses/{POSE_LIBRARY}"})


async def pose_get(request):
    ws = studio_of(request).workspace
    name = request.path_params["name"]
    char = character_named(request, "character")
    if ws.pose_path(name).is_file():
        return JSONResponse({"name": name, "builtin": False, "pose": ws.saved_poses().get(name)})
    if name in char.poses:
        return JSONResponse({"name": name, "builtin": True, "pose": dict(char.poses[name])})
    raise ApiError(404, f"no pose {name!r}")


async def pose_put(request):
    ws = studio_of(request).workspace
    name = request.path_params["name"]
    existed = ws.pose_path(name).exists()
    char = character_named(request, "character")
    pose = validate_pose(await read_pose_body(request), char)
    ws.save_pose(name, pose)
    return JSONResponse({"name": name, "pose": pose}, status_code=200 if existed else 201)


routes = [
    Route("/api/poses", poses_list),
    Route("/api/poses/{name}", pose_get, methods=["GET"]),
    Route("/api/poses/{name}", pose_put, methods=["PUT"]),
]
