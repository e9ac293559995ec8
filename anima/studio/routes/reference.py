"""Reference data: the label registry, the characters (descriptor, geoms, forward
kinematics of a pose) and the scene types."""

from __future__ import annotations

import asyncio

from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.routing import Route

from anima import characters
from anima.studio.routes.bodies import read_pose_body
from anima.studio.routes.errors import ApiError
from anima.studio.state import studio_of
from anima.studio.workspace import validate_pose

DEFAULT_CHARACTER = "walker"


def character_named(request: Request, key: str) -> characters.Character:
    """The character the query parameter ``key`` names (default walker): a bundled name
    or a descriptor's path from the workspace's root; 404 if there is none, 400 for a
    path (or an MJCF) leading out of the workspace, 422 for a broken descriptor. The
    character routes take ``?name=``, the pose routes ``?character=``."""
    name = request.query_params.get(key, DEFAULT_CHARACTER)
    try:
        return studio_of(request).workspace.character(name)
    except KeyError:
        raise ApiError(404, f"no character {name!r} (characters: {', '.join(characters.BUNDLED)}, "
                            "or a descriptor file in the workspace)") from None


def character_json(char: characters.Character) -> dict:
    """The character descriptor of ``GET /api/character``."""
    return {
        "name": char.name,
        "root": char.root,
        "bodies": list(char.bodies),
        "joints": [{"name": j.name, "dofs": [d.name for d in j.dofs], "torque_limit": j.torque_limit}
                   for j in char.joints],
        "dofs": [{"name": d.name, "joint": j.name, "axis": list(d.axis), "range_deg": list(d.range_deg),
                  "mirror": d.mirror} for j in char.joints for d in j.dofs],
        "limb_pairs": {pair: {"left": left, "right": right}
                       for pair, (left, right) in char.limb_pairs.items()},
        "ground_ok": sorted(char.ground_ok),
        "roles": dict(char.roles),
        "poses": {k: dict(v) for k, v in char.poses.items()},
    }


def placed_data(model, layout, *, forward: bool = True):
    """MuJoCo data of ``model`` at its start (``layout.qpos0``: standing on the ground),
    with every world pose computed (``forward``: the whole model; else kinematics only)."""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = layout.qpos0
    (mujoco.mj_forward if forward else mujoco.mj_kinematics)(model, data)
    return data


def model_json(model, layout, bodies) -> dict:
    """What a page draws: the model's geoms and meshes at its start and the streamed
    bodies (the body of the play socket's ``hello``)."""
    from anima.studio import play as play_lib

    return play_lib.describe_model(model, placed_data(model, layout), bodies)


async def labels(request):
    from anima import labels as registry

    return JSONResponse([{"name": l.name, "kind": l.kind, "unit": l.unit,
                          "description": l.description} for l in registry.REGISTRY.values()])


async def characters_list(request):
    """The bundled characters' names, then the workspace's descriptors (paths from its root)."""
    found = await asyncio.to_thread(studio_of(request).workspace.character_files)
    return JSONResponse([*characters.BUNDLED, *found])


async def scenes_list(request):
    import anima.scenes as scenes

    return JSONResponse({name: dict(opts) for name, opts in scenes.SCENES.items()})


async def character(request):
    return JSONResponse(character_json(character_named(request, "name")))


async def character_geoms(request):
    char = character_named(request, "name")

    def describe():
        from anima.physics.model import build

        model, layout = build(char, pose_deg=char.poses.get("stand"))
        return model_json(model, layout, char.bodies)
    return JSONResponse(await asyncio.to_thread(describe))


async def character_fk(request):
    char = character_named(request, "name")
    body = await read_pose_body(request)
    pose = validate_pose({} if body is None else body, char)

    def kinematics():
        from anima.physics.model import build

        model, layout = build(char, pose_deg=pose)  # placed standing on the ground
        data = placed_data(model, layout, forward=False)
        return {name: [float(x) for x in (*data.xpos[b], *data.xquat[b])]
                for name, b in zip(char.bodies, layout.body_ids)}
    return JSONResponse({"bodies": await asyncio.to_thread(kinematics)})


routes = [
    Route("/api/labels", labels),
    Route("/api/characters", characters_list),
    Route("/api/scenes", scenes_list),
    Route("/api/character", character),
    Route("/api/character/geoms", character_geoms),
    Route("/api/character/fk", character_fk, methods=["POST"]),
]
