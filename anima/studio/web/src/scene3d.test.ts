import { describe, expect, it } from "vitest";
import { geometryFor, meshGeometry, type Geom, type MeshData } from "./scene3d";

// A unit cube centred on the origin as the server sends it (MuJoCo's mesh_vert and
// mesh_face, flattened): 8 corners, 12 triangles wound outwards.
const CUBE: MeshData = {
  vertices: [-0.5, -0.5, -0.5, 0.5, -0.5, -0.5, 0.5, 0.5, -0.5, -0.5, 0.5, -0.5,
    -0.5, -0.5, 0.5, 0.5, -0.5, 0.5, 0.5, 0.5, 0.5, -0.5, 0.5, 0.5],
  faces: [0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
    1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7],
};

describe("mesh geometry", () => {
  it("draws every triangle from the vertices sent", () => {
    const geo = meshGeometry(CUBE);
    const pos = geo.getAttribute("position");
    expect(pos.count).toBe(36); // 12 triangles, 3 corners each
    for (let t = 0; t < 12; t++) {
      for (let c = 0; c < 3; c++) {
        const v = CUBE.faces[3 * t + c];
        expect([pos.getX(3 * t + c), pos.getY(3 * t + c), pos.getZ(3 * t + c)])
          .toEqual(CUBE.vertices.slice(3 * v, 3 * v + 3));
      }
    }
    geo.computeBoundingBox();
    expect(geo.boundingBox!.min.toArray()).toEqual([-0.5, -0.5, -0.5]);
    expect(geo.boundingBox!.max.toArray()).toEqual([0.5, 0.5, 0.5]);
  });

  it("gives each face its own outward normal (flat shading)", () => {
    const geo = meshGeometry(CUBE);
    const pos = geo.getAttribute("position");
    const normal = geo.getAttribute("normal");
    for (let i = 0; i < pos.count; i++) {
      const n = [normal.getX(i), normal.getY(i), normal.getZ(i)];
      // a cube face's normal is one axis: the one where the corner's coordinate is
      // the face's; the three corners of a triangle share it
      const axis = n.findIndex((x) => Math.abs(x) > 0.5);
      expect(n.map((x) => Math.abs(x))).toEqual([0, 1, 2].map((k) => (k === axis ? 1 : 0)));
      const corner = [pos.getX(i), pos.getY(i), pos.getZ(i)];
      expect(Math.sign(n[axis])).toBe(Math.sign(corner[axis]));
    }
  });

  it("is what a mesh geom draws; a mesh not sent is not drawn", () => {
    const geom: Geom = { name: "hull", type: "mesh", size: [0, 0, 0], body: "hull", pos: [0, 0, 0],
      quat: [1, 0, 0, 0], rgba: [1, 1, 1, 1], mesh: "cube" };
    expect(geometryFor(geom, { cube: CUBE })!.getAttribute("position").count).toBe(36);
    expect(geometryFor(geom, {})).toBeNull();
    expect(geometryFor({ ...geom, mesh: undefined }, { cube: CUBE })).toBeNull();
  });
});
