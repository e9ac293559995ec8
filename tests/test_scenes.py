"""Scenes: options, geometry (checked with ray casts) and the character standing in each."""

import mujoco
import numpy as np
import pytest

from anima import scenes
from anima import characters
WALKER = characters.get("walker")
from anima.physics.cpu import CpuBackend
from anima.physics.model import build

SUB = 4


def ray(m, d, pnt, vec):
    """Distance along unit vec from pnt to the first static geom hit, or None."""
    geomid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(m, d, np.asarray(pnt, float), np.asarray(vec, float), None, 1, -1, geomid)
    return None if dist < 0 else dist


def scene_model(name, options=None):
    m = scenes.scene_spec(name, options).compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def test_names_and_option_defaults():
    assert tuple(scenes.SCENES) == ("flat", "stairs", "doors")
    assert scenes.SCENES["stairs"]["steps"] == 10 and scenes.SCENES["stairs"]["step_height"] == 0.1
    assert scenes.SCENES["doors"]["walls"] == 3 and scenes.SCENES["doors"]["door_width"] == 1.0
    o = scenes.resolve_options("stairs", {"steps": 4.0, "step_height": 1})
    assert o["steps"] == 4 and isinstance(o["steps"], int) and isinstance(o["step_height"], float)
    assert o["step_depth"] == 0.4 and o["start"] == 2.0


@pytest.mark.parametrize("name, options, words", [
    ("lava", None, "unknown scene"),
    ("stairs", {"stepheight": 0.1}, "no option 'stepheight'"),
    ("flat", {"size": 3}, "no option"),
    ("stairs", {"steps": 2.5}, "integer"),
    ("stairs", {"steps": 0}, "> 0"),
    ("doors", {"door_width": "wide"}, "number"),
    ("doors", {"door_width": 7.0}, "smaller"),
    ("doors", {"spacing": float("nan")}, "finite"),
])
def test_bad_options_raise(name, options, words):
    with pytest.raises(ValueError, match=words):
        scenes.resolve_options(name, options)


def test_stairs_geometry():
    opts = {"step_height": 0.15, "step_depth": 0.3, "steps": 5, "start": 1.5}
    m, d = scene_model("stairs", opts)
    f = scenes.scene_features("stairs", opts)
    np.testing.assert_allclose(f["step_x"], [1.5, 1.8, 2.1, 2.4, 2.7])
    np.testing.assert_allclose(f["step_top"], [0.15, 0.30, 0.45, 0.60, 0.75])
    # straight down onto the floor before the stairs, then onto the middle of each step
    assert ray(m, d, [1.0, 0.0, 5.0], [0, 0, -1]) == pytest.approx(5.0)
    for i in range(5):
        x = 1.5 + 0.3 * i + 0.15
        assert 5.0 - ray(m, d, [x, 0.3, 5.0], [0, 0, -1]) == pytest.approx(0.15 * (i + 1))
        np.testing.assert_allclose(scenes.ground_height(f, x), 0.15 * (i + 1))
    # a landing at the top, the floor again after it
    top = ray(m, d, [3.0 + 0.3 + 2.0, 0.0, 5.0], [0, 0, -1])
    assert 5.0 - top == pytest.approx(0.75)
    assert ray(m, d, [f["top_x"] + 0.5, 0.0, 5.0], [0, 0, -1]) == pytest.approx(5.0)
    # each riser faces -x at its promised x: a horizontal ray just below a step's top
    for i in range(5):
        z = 0.15 * (i + 1) - 0.01
        assert ray(m, d, [0.0, 0.0, z], [1, 0, 0]) == pytest.approx(1.5 + 0.3 * i)


def test_doors_geometry():
    opts = {"walls": 2, "spacing": 3.0, "start": 2.0, "door_width": 1.2, "door_offset": 0.5}
    m, d = scene_model("doors", opts)
    f = scenes.scene_features("doors", opts)
    assert f["wall_x"] == (2.0, 5.0)
    np.testing.assert_allclose(f["door_y"], [-0.1, 1.1])
    half_t = f["thickness"] / 2
    # beside the opening, at chest height, a ray along +x hits the first wall's face
    for y in (-0.5, 1.5, 2.9, -2.9):
        assert ray(m, d, [0.0, y, 1.3], [1, 0, 0]) == pytest.approx(2.0 - half_t)
    # through the openings it passes both walls
    for y in (0.0, 0.5, 1.0):
        assert ray(m, d, [0.0, y, 1.3], [1, 0, 0]) is None
    # above the walls and beyond their ends it passes too
    assert ray(m, d, [0.0, 2.0, 2.6], [1, 0, 0]) is None
    assert ray(m, d, [0.0, 3.2, 1.0], [1, 0, 0]) is None
    # behind the first wall's opening, the second wall blocks beside its own opening
    assert ray(m, d, [3.0, 2.0, 1.0], [1, 0, 0]) == pytest.approx(2.0 - half_t)
    # walls live in a static body of their own, the floor in the world body
    walls = m.body("walls")
    assert walls.jntnum[0] == 0 and walls.parentid[0] == 0
    assert {m.geom_bodyid[g] for g in range(m.ngeom) if m.geom(g).name.startswith("wall_")} == {walls.id}
    assert m.geom_bodyid[m.geom("floor").id] == 0


@pytest.mark.parametrize("scene", ["flat", "stairs", "doors"])
def test_character_stands_in_every_scene(scene):
    m, lay = build(WALKER, scene=scene)
    be = CpuBackend(m, lay, nsim=2, substeps=SUB)
    z0 = lay.qpos0[2]
    assert abs(z0 - 1.0) < 1e-9  # on the floor at the origin (before the stairs, the walls)
    for _ in range(100):  # 2 s
        assert not be.step(np.zeros((2, 26)), np.ones((2, 13))).any()
        r = be.raw()
        touching = r.sensordata[:, lay.contact_adr] > 0
        assert not touching[:, ~lay.ground_ok].any()
        assert touching[:, lay.ground_ok].all()
    assert np.abs(be.raw().qpos[:, 2] - z0).max() < 0.01


def test_placed_on_a_step():
    opts = {"start": 1.0}
    m, lay = build(WALKER, scene="stairs", scene_options=opts, root_xy=(1.0 + 0.4 * 2 + 0.1, 0.0))
    # the feet span x in [-0.075, 0.175] around the ankle: all on the third step (top 0.3)
    assert lay.qpos0[2] == pytest.approx(1.3)
    be = CpuBackend(m, lay, nsim=1, substeps=SUB)
    for _ in range(50):
        assert not be.step(np.zeros((1, 26)), np.ones((1, 13))).any()
    r = be.raw()
    assert abs(r.qpos[0, 2] - 1.3) < 0.01
    assert (r.sensordata[0, lay.contact_adr][lay.ground_ok] > 0).all()


def fly_toward_walls(y):
    """The character, weightless, drifting at 2 m/s along +x from 1.5 m before a wall.

    Returns the final raw state, the layout, the number of steps with a wall
    contact, and whether every contact sensor counted exactly its body's
    contacts with geoms of the world body (floor) at every step."""
    m, lay = build(WALKER, scene="doors", root_xy=(1.5, y))
    m.opt.gravity[:] = 0.0
    be = CpuBackend(m, lay, nsim=1, substeps=SUB)
    qpos = lay.qpos0.copy()
    qpos[2] += 0.05  # off the floor
    qvel = np.zeros((1, m.nv))
    qvel[0, 0] = 2.0
    be.reset([0], qpos[None], qvel)
    walls = m.body("walls").id
    wall_steps, exact = 0, True
    for _ in range(100):  # 2 s: 4 m of free flight
        assert not be.step(np.zeros((1, 26)), np.ones((1, 13))).any()
        d = be.batch.get_data(0)
        ground = np.zeros(m.nbody)
        wall = False
        for c in d.contact[:d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
            wall |= walls in (b1, b2)
            if 0 in (b1, b2):
                ground[b1 + b2] += 1
        wall_steps += wall
        exact &= np.array_equal(be.raw().sensordata[0, lay.contact_adr], ground[lay.body_ids])
    return be.raw(), lay, wall_steps, exact


def test_a_wall_blocks_and_touching_it_is_not_ground_contact():
    r, lay, wall_steps, exact = fly_toward_walls(1.5)  # beside the opening
    front = scenes.scene_features("doors")["wall_x"][0] - 0.1
    assert wall_steps >= 3  # it bounces off
    assert exact  # contact sensors count floor contacts only, never the wall's
    assert r.xpos[0, lay.body_ids, 0].max() < front + 0.01  # nothing went through


def test_the_door_lets_the_character_through():
    r, lay, wall_steps, exact = fly_toward_walls(0.0)  # through the 1 m opening
    assert wall_steps == 0 and exact
    assert r.qpos[0, 0] > scenes.scene_features("doors")["wall_x"][0] + 1.0
