"""Scenes: the world a character lives in, composed with ``mujoco.MjSpec``.

A scene adds geoms to a spec's world: ``flat`` (a plane), ``stairs`` (a flat
run-up, then steps going up along +x, then a landing) and ``doors`` (walls
perpendicular to +x, each with one door opening). Options and their defaults
are in :data:`SCENES`; :func:`resolve_options` checks names and types.

Contact conventions (see the character's MJCF): scene geoms have contype=0,
conaffinity=1, character geoms contype=1, conaffinity=0, so the character
collides with the world and never with itself. Geoms that count as *ground*
(floor, steps) are in the world body, which the characters' contact sensors
name; walls are in a separate static body called ``walls``, so touching a wall
is not ground contact.

World axes are MuJoCo's: x forward, y left, z up. The character starts near
the origin, facing +x.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import mujoco
import numpy as np

# scene name -> option -> default; an int default means the option is an integer
SCENES: dict[str, dict[str, float | int]] = {
    "flat": {},
    "stairs": {
        "step_height": 0.1,  # m, rise of each step
        "step_depth": 0.4,   # m, run of each step along x
        "steps": 10,         # number of steps
        "start": 2.0,        # m, x of the first step's riser
        "width": 4.0,        # m, extent of the steps along y, centred on y = 0
        "landing": 4.0,      # m, length along x of the flat top after the last step
    },
    "doors": {
        "walls": 3,          # number of walls
        "spacing": 4.0,      # m, between consecutive walls along x
        "start": 3.0,        # m, x of the first wall's centre plane
        "door_width": 1.0,   # m, width of each opening along y
        "door_offset": 0.0,  # m, y of the openings' centres
        "wall_height": 2.5,  # m
        "wall_width": 6.0,   # m, extent of each wall along y, centred on y = 0
        "thickness": 0.2,    # m, along x
    },
}

# scene name -> the tracking camera of ``anima render`` (distance m, azimuth and
# elevation deg): from the side, or from above and behind where walls taller than the
# character would hide it
VIEWS: dict[str, tuple[float, float, float]] = {"doors": (5.0, 15.0, -50.0)}
SIDE_VIEW = (3.5, 120.0, -15.0)


def camera_view(name: str) -> tuple[float, float, float]:
    """(distance, azimuth, elevation) of the render camera that tracks the pelvis."""
    return VIEWS.get(name, SIDE_VIEW)


# lower bounds of the numeric options (inclusive unless noted in _POSITIVE)
_POSITIVE = {"step_depth", "steps", "width", "landing", "walls", "spacing",
             "door_width", "wall_height", "wall_width", "thickness"}
_NONNEGATIVE = {"step_height", "start"}
_MAXIMUM = {"steps": 200, "walls": 200}  # more would only slow the model's compilation

WORLD_CONTYPE, WORLD_CONAFFINITY = 0, 1
FLOOR_RGBA = (0.55, 0.60, 0.65, 1.0)
STEP_RGBA = (0.62, 0.55, 0.45, 1.0)
WALL_RGBA = (0.70, 0.70, 0.75, 1.0)


def resolve_options(name: str, options: Mapping[str, Any] | None = None) -> dict[str, float | int]:
    """The scene's options with defaults filled in; ValueError for an unknown
    scene or option, a wrong type or an out-of-range value."""
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; scenes: {', '.join(SCENES)}")
    defaults = SCENES[name]
    out: dict[str, float | int] = dict(defaults)
    for key, value in (options or {}).items():
        if key not in defaults:
            known = ", ".join(defaults) or "none"
            raise ValueError(f"scene {name!r} has no option {key!r}; options: {known}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"scene option {name}.{key} must be a number (got {value!r})")
        if isinstance(defaults[key], int):
            if float(value) != int(value):
                raise ValueError(f"scene option {name}.{key} must be an integer (got {value!r})")
            value = int(value)
        else:
            value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"scene option {name}.{key} must be finite (got {value!r})")
        if key in _POSITIVE and value <= 0:
            raise ValueError(f"scene option {name}.{key} must be > 0 (got {value!r})")
        if key in _NONNEGATIVE and value < 0:
            raise ValueError(f"scene option {name}.{key} must be >= 0 (got {value!r})")
        if key in _MAXIMUM and value > _MAXIMUM[key]:
            raise ValueError(f"scene option {name}.{key} must be at most {_MAXIMUM[key]} "
                             f"(got {value!r})")
        out[key] = value
    if name == "doors" and out["door_width"] >= out["wall_width"]:
        raise ValueError("scene option doors.door_width must be smaller than doors.wall_width")
    if name == "doors" and abs(out["door_offset"]) + out["door_width"] / 2 > out["wall_width"] / 2:
        raise ValueError("scene option doors.door_offset puts the opening outside the wall")
    return out


def scene_features(name: str, options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Geometry of a scene, for placement, info labels, tests and the studio.

    Keys: ``name``, ``options`` (resolved); for stairs ``step_x`` (x of each
    step's riser, first to last), ``step_top`` (height of each step's top),
    ``top_x`` (x where the landing ends), ``top_height``; for doors ``wall_x``
    (x of each wall's centre plane), ``door_y`` ((lo, hi) of the opening along
    y), ``thickness``, ``wall_height``, ``wall_y`` ((lo, hi) of the walls).
    """
    o = resolve_options(name, options)
    f: dict[str, Any] = {"name": name, "options": o}
    if name == "stairs":
        n, h, d = o["steps"], o["step_height"], o["step_depth"]
        f["step_x"] = tuple(round(o["start"] + i * d, 9) for i in range(n))
        f["step_top"] = tuple(round((i + 1) * h, 9) for i in range(n))
        f["top_x"] = round(o["start"] + n * d + o["landing"], 9)
        f["top_height"] = round(n * h, 9)
        f["width"] = o["width"]
    elif name == "doors":
        f["wall_x"] = tuple(round(o["start"] + k * o["spacing"], 9) for k in range(o["walls"]))
        c, w = o["door_offset"], o["door_width"]
        f["door_y"] = (c - w / 2, c + w / 2)
        f["wall_y"] = (-o["wall_width"] / 2, o["wall_width"] / 2)
        f["thickness"] = o["thickness"]
        f["wall_height"] = o["wall_height"]
    return f


def ground_height(features: Mapping[str, Any], x) -> np.ndarray:
    """Height of the walkable ground (floor or step top) at x (array-like); it does
    not depend on y: the stairs are treated as infinitely wide, the floor is under them."""
    x = np.asarray(x, dtype=float)
    if features["name"] != "stairs":
        return np.zeros_like(x)
    edges = np.asarray(features["step_x"])
    tops = np.asarray(features["step_top"])
    # number of risers at or behind x gives the step index (0: floor before the stairs)
    k = np.searchsorted(edges, x, side="right")
    h = np.where(k > 0, tops[np.maximum(k - 1, 0)], 0.0)
    return np.where(x >= features["top_x"], 0.0, h)


def _static_geom(body: mujoco.MjsBody, name: str, **kw) -> mujoco.MjsGeom:
    g = body.add_geom(name=name, **kw)
    g.contype = WORLD_CONTYPE
    g.conaffinity = WORLD_CONAFFINITY
    g.condim = 3
    g.friction = [1.0, 0.02, 0.001]
    return g


def add_scene(spec: mujoco.MjSpec, name: str = "flat",
              options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Add scene ``name`` to ``spec``'s world (floor, lights, steps, walls);
    return :func:`scene_features`."""
    f = scene_features(name, options)
    o = f["options"]
    world = spec.worldbody

    tex = spec.add_texture(name="anima_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.45, 0.50, 0.55], rgb2=[0.60, 0.65, 0.70],
                           mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.8, 0.8, 0.8])
    mat = spec.add_material(name="anima_grid", texrepeat=[1, 1], texuniform=True, reflectance=0.05)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    world.add_light(name="anima_sun", pos=[0, 0, 6], dir=[0.2, 0.3, -1],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.8, 0.8, 0.8],
                    castshadow=True)
    # infinite plane (size 0 renders as a large plane)
    _static_geom(world, "floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                 material="anima_grid", rgba=list(FLOOR_RGBA))

    if name == "stairs":
        half_w = o["width"] / 2
        d = o["step_depth"]
        n = o["steps"]
        for i, (x0, top) in enumerate(zip(f["step_x"], f["step_top"])):
            # a solid block from the floor to the step's top; the last one carries the landing
            length = d + (o["landing"] if i == n - 1 else 0.0)
            if top <= 0:
                continue  # step_height 0: nothing to add
            _static_geom(world, f"step_{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                         pos=[x0 + length / 2, 0, top / 2], size=[length / 2, half_w, top / 2],
                         rgba=list(STEP_RGBA))
    elif name == "doors":
        walls = world.add_body(name="walls")  # static: no joints
        half_t = o["thickness"] / 2
        h = o["wall_height"]
        (ylo, yhi), (wlo, whi) = f["door_y"], f["wall_y"]
        for k, x in enumerate(f["wall_x"]):
            for side, (a, b) in (("right", (wlo, ylo)), ("left", (yhi, whi))):
                if b - a <= 1e-9:
                    continue
                _static_geom(walls, f"wall_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_BOX,
                             pos=[x, (a + b) / 2, h / 2], size=[half_t, (b - a) / 2, h / 2],
                             rgba=list(WALL_RGBA))
    return f


def scene_spec(name: str = "flat", options: Mapping[str, Any] | None = None) -> mujoco.MjSpec:
    """A spec holding only the scene (no character)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"scene_{name}"
    add_scene(spec, name, options)
    return spec
