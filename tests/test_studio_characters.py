"""The studio's characters from the workspace: listed, served, drawn (meshes included),
and kept inside the workspace."""

import struct
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("starlette")
from starlette.testclient import TestClient  # noqa: E402

from anima import characters  # noqa: E402
from anima.studio import create_app  # noqa: E402

# A box hull, 0.4 x 0.2 x 0.1 m from its corner at the body's origin (its centre is
# not the origin and its sides differ: MuJoCo moves and turns its vertices).
HULL_VERTICES = np.array([[x, y, z] for x in (0, 0.4) for y in (0, 0.2) for z in (0, 0.1)])
HULL_FACES = [(0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3), (0, 1, 3), (0, 3, 2),
              (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6)]

FLAPPER_XML = """\
<mujoco model="flapper">
  <asset><mesh name="hull" file="{stl}"/></asset>
  <worldbody>
    <body name="hull" pos="0 0 0.3">
      <freejoint name="root"/>
      <geom name="hull" type="mesh" mesh="hull" rgba="0.9 0.1 0.1 1"/>
      <body name="left_flap" pos="0.2 0.2 0.05">
        <joint name="left_flap_pitch" type="hinge" axis="0 1 0" range="-45 45"/>
        <geom type="capsule" fromto="0 0 0 0 0.2 0" size="0.02"/>
      </body>
      <body name="right_flap" pos="0.2 0 0.05">
        <joint name="right_flap_pitch" type="hinge" axis="0 1 0" range="-45 45"/>
        <geom type="capsule" fromto="0 0 0 0 -0.2 0" size="0.02"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def descriptor(mjcf: str) -> dict:
    return {
        "name": "flapper", "mjcf": mjcf, "root": "hull",
        "joints": [{"body": f"{side}_flap", "dofs": {f"{side}_flap_pitch": 1},
                    "torque_limit": 5, "kp": 10, "kv": 1} for side in ("left", "right")],
        "pairs": {"flaps": ["left_flap", "right_flap"]},
        "ground_contacts": ["hull"],
        "poses": {"up": {"left_flap_pitch": 30, "right_flap_pitch": 30}},
    }


def write_stl(path: Path, vertices: np.ndarray, faces) -> None:
    """A binary STL: an 80-byte header, the triangle count, then per triangle a normal
    (left 0: readers compute it), three corners and a 2-byte attribute."""
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(faces)))
        for tri in faces:
            f.write(struct.pack("<3f", 0, 0, 0))
            for i in tri:
                f.write(struct.pack("<3f", *vertices[i]))
            f.write(b"\0\0")


def write_character(folder: Path, name: str, stl: str = "hull.stl", mjcf: str | None = None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.xml").write_text(FLAPPER_XML.format(stl=stl))
    (folder / f"{name}.yaml").write_text(yaml.safe_dump(descriptor(mjcf or f"{name}.xml")))


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A workspace with a character in robots/ (and two whose files are outside it),
    descriptors where the search must not look, and a client."""
    base = tmp_path_factory.mktemp("studio-characters")
    outside, ws = base / "outside", base / "ws"
    write_character(outside, "away")
    write_stl(outside / "hull.stl", HULL_VERTICES, HULL_FACES)
    robots = ws / "robots"
    write_character(robots, "flapper")
    write_stl(robots / "hull.stl", HULL_VERTICES, HULL_FACES)
    (robots / "escape.yaml").write_text(yaml.safe_dump(descriptor("../../outside/away.xml")))
    write_character(robots, "stray_mesh", stl="../../outside/hull.stl")
    (robots / "notes.yaml").write_text("mjcf_notes: not a descriptor\nroot: 1\n")
    for hidden in ("node_modules/pkg", ".cache", "runs/old"):
        write_character(ws / hidden, "skipped")
    (ws / "runs" / "old" / "checkpoints").mkdir()
    with TestClient(create_app(ws), headers={"origin": "http://testserver"}) as client:
        yield client, ws, outside


def test_the_list_has_the_bundled_and_the_workspace_characters(env):
    client, _, _ = env
    assert client.get("/api/characters").json() == [
        *characters.BUNDLED, "robots/escape.yaml", "robots/flapper.yaml", "robots/stray_mesh.yaml"]


def test_a_workspace_character_is_served(env):
    client, _, _ = env
    char = client.get("/api/character?name=robots/flapper.yaml").json()
    assert char["name"] == "flapper" and char["bodies"] == ["hull", "left_flap", "right_flap"]
    assert char["limb_pairs"] == {"flaps": {"left": "left_flap", "right": "right_flap"}}
    assert [d["name"] for d in char["dofs"]] == ["left_flap_pitch", "right_flap_pitch"]
    assert char["dofs"][0]["range_deg"] == [-45.0, 45.0]
    assert char["ground_ok"] == ["hull"] and set(char["poses"]) == {"stand", "up"}
    poses = client.get("/api/poses?character=robots/flapper.yaml").json()
    assert poses["builtin"]["up"] == {"left_flap_pitch": 30.0, "right_flap_pitch": 30.0}
    fk = client.post("/api/character/fk?name=robots/flapper.yaml",
                     json={"left_flap_pitch": 30}).json()["bodies"]
    assert set(fk) == {"hull", "left_flap", "right_flap"}


@pytest.mark.parametrize("name, status", [
    ("robots/none.yaml", 404), ("nobody", 404), ("../outside/away.yaml", 400),
    ("/etc/away.yaml", 400), (".cache/skipped.yaml", 400), ("robots/flapper.xml", 404),
])
def test_unknown_or_outside_names_are_refused(env, name, status):
    client, _, _ = env
    r = client.get("/api/character", params={"name": name})
    assert r.status_code == status and "\n" not in r.json()["error"], r.text


def test_a_descriptor_whose_files_are_outside_is_refused(env):
    client, _, _ = env
    r = client.get("/api/character?name=robots/escape.yaml")
    assert r.status_code == 400
    assert r.json()["error"] == ("robots/escape.yaml: mjcf: must be a file inside the workspace "
                                 "(got '../../outside/away.xml')")
    r = client.get("/api/character/geoms?name=robots/stray_mesh.yaml")
    assert r.status_code == 400
    error = r.json()["error"]
    assert error.startswith("robots/stray_mesh.yaml: mjcf: stray_mesh.xml reads ") and "outside" in error
    assert "\n" not in error


def test_a_spec_names_a_workspace_character_relative_to_itself(env):
    client, ws, _ = env
    spec = {"character": "../../robots/flapper.yaml", "symmetry": {"flaps": "S"},
            "locks": {"left_flap": ["rotation"]},
            "rewards": [{"label": "CoMVelX", "objective": "maximize", "tol_min": 0.0, "tol_max": 1.0,
                         "priority": 0.1}]}
    r = client.put("/api/specs/boats/one.yaml", json=spec)
    assert r.status_code in (200, 201), r.text
    assert yaml.safe_load((ws / "specs" / "boats" / "one.yaml").read_text())["character"] == spec["character"]
    assert client.post("/api/check?path=boats/two.yaml", json=spec).status_code == 200
    r = client.post("/api/check", json=spec)  # from specs/ that path leaves the workspace
    assert r.status_code == 422 and r.json()["path"] == "character"
    r = client.post("/api/check", json={**spec, "character": "../robots/escape.yaml"})
    assert r.status_code == 422 and r.json()["path"] == "character"
    assert "mjcf: must be a file inside the workspace" in r.json()["error"]


def test_the_model_to_draw_carries_its_meshes(env):
    """The hull's vertices, placed by its geom's pos and quat, are the STL's corners in
    the body's frame; its faces are the STL's 12 triangles."""
    client, _, _ = env
    out = client.get("/api/character/geoms?name=robots/flapper.yaml").json()
    hull = next(g for g in out["geoms"] if g["name"] == "hull")
    assert hull["type"] == "mesh" and hull["mesh"] == "hull" and hull["body"] == "hull"
    mesh = out["meshes"]["hull"]
    vertices = np.array(mesh["vertices"]).reshape(-1, 3)
    faces = np.array(mesh["faces"]).reshape(-1, 3)
    assert vertices.shape == (8, 3) and faces.shape == (12, 3)
    assert set(faces.ravel()) == set(range(8))
    w, x, y, z = hull["quat"]
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    in_body = vertices @ rotation.T + np.array(hull["pos"])
    assert sorted(map(tuple, np.round(in_body, 4))) == sorted(map(tuple, np.round(HULL_VERTICES, 4)))
    assert all(v == round(v, 5) for v in mesh["vertices"])


def test_a_model_without_meshes_sends_none(env):
    client, _, _ = env
    assert client.get("/api/character/geoms?name=walker").json()["meshes"] == {}
