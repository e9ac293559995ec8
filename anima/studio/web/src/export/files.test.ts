import { describe, expect, it } from "vitest";
import { applyPatches, assetFiles, forMujoco3, gunzip } from "./files";

describe("gunzip", () => {
  it("inflates gzip data and passes anything else through", async () => {
    const wasm = Uint8Array.from([0, 0x61, 0x73, 0x6d, 1, 0, 0, 0, ...Array(1000).fill(7)]);
    const stream = new Blob([wasm]).stream().pipeThrough(new CompressionStream("gzip"));
    const packed = new Uint8Array(await new Response(stream).arrayBuffer());
    expect(packed.length).toBeLessThan(wasm.length);
    expect(await gunzip(packed)).toEqual(wasm);
    expect(await gunzip(wasm)).toBe(wasm); // a host that sent Content-Encoding: gzip inflated it already
  });
});

describe("assetFiles", () => {
  it("lists the files scene.xml reads, under the compiler's folders", () => {
    const xml = `<mujoco>
      <compiler angle="radian" meshdir="model" texturedir="tex/"/>
      <!-- <mesh file="commented.stl"/> -->
      <asset>
        <mesh name="a" file="a.stl"/>
        <mesh name="b" file='sub/b.obj' scale="1 1 1"/>
        <texture name="t" type="2d" file="wood.png"/>
        <texture name="grid" type="2d" builtin="checker" width="8" height="8"/>
        <hfield name="h" file="h.png" size="1 1 1 1"/>
        <mesh name="a2" file="a.stl"/>
      </asset>
    </mujoco>`;
    expect(assetFiles(xml)).toEqual(["model/a.stl", "model/sub/b.obj", "tex/wood.png", "model/h.png"]);
    expect(assetFiles('<mujoco><asset><mesh file="x.stl"/></asset></mujoco>')).toEqual(["x.stl"]);
    expect(assetFiles('<mujoco><compiler assetdir="assets"/><asset><texture file="t.png"/></asset></mujoco>')).toEqual(["assets/t.png"]);
  });
});

describe("forMujoco3", () => {
  it("drops MuJoCo 4's input=\"pos\" from general actuators only", () => {
    const xml = `<actuator>
      <general name="a" joint="a" input="pos" biastype="affine" gainprm="500"/>
      <general name="b" joint="b" gainprm="1"/>
    </actuator><custom input="pos"/>`;
    expect(forMujoco3(xml)).toBe(`<actuator>
      <general name="a" joint="a" biastype="affine" gainprm="500"/>
      <general name="b" joint="b" gainprm="1"/>
    </actuator><custom input="pos"/>`);
  });
});

describe("applyPatches", () => {
  it("writes arrays and struct fields, and refuses a field of another size or none", () => {
    const model = { body_pos: new Float64Array(6), opt: { timestep: 0.002 }, nq: 7 };
    applyPatches(model, { body_pos: [1, 2, 3, 4, 5, 6], "opt.timestep": [0.005] });
    expect(Array.from(model.body_pos)).toEqual([1, 2, 3, 4, 5, 6]);
    expect(model.opt.timestep).toBe(0.005);
    expect(() => applyPatches(model, { body_pos: [1] })).toThrow(/body_pos has 6 numbers in this MuJoCo, 1 in the manifest/);
    expect(() => applyPatches(model, { bvh_new: [1] })).toThrow(/bvh_new is not a numeric field/);
    // MuJoCo 4's eq_data rows have 12 slots, 3.14's 11: the first 11 of each row
    const two = { neq: 2, eq_data: new Float64Array(22) };
    const rows = [...Array(12).keys()].concat([...Array(12).keys()].map((i) => 100 + i));
    applyPatches(two, { eq_data: rows });
    expect(Array.from(two.eq_data)).toEqual([...Array(11).keys()].concat([...Array(11).keys()].map((i) => 100 + i)));
  });
});
