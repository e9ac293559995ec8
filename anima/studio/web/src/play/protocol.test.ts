import { describe, expect, it } from "vitest";
import {
  channelsOf,
  clamp,
  component,
  fmt,
  fmtVec,
  parseServerMessage,
  sliderStep,
  type PositionItem,
} from "./protocol";

describe("parseServerMessage", () => {
  it("accepts the four kinds", () => {
    const f = parseServerMessage(JSON.stringify({ type: "frame", t: 0.1, bodies: {}, targets: {} }));
    expect(f.type).toBe("frame");
    expect(parseServerMessage('{"type":"ack","of":"set"}')).toEqual({ type: "ack", of: "set" });
    expect(parseServerMessage('{"type":"error","error":"x"}').type).toBe("error");
    const h = parseServerMessage(JSON.stringify({ type: "hello", ctrl_dt: 0.025, items: [], geoms: [] }));
    expect(h.type).toBe("hello");
  });
  it("rejects what it cannot use with one line", () => {
    expect(() => parseServerMessage("{")).toThrow(/not JSON/);
    expect(() => parseServerMessage("[1]")).toThrow(/not an object/);
    expect(() => parseServerMessage('{"type":"nope"}')).toThrow(/unknown message type: "nope"/);
    expect(() => parseServerMessage('{"type":"hello"}')).toThrow(/hello without/);
    expect(() => parseServerMessage('{"type":"frame","t":1}')).toThrow(/frame without/);
  });
});

describe("channels and values", () => {
  const hand: PositionItem = { label: "LeftHand", kind: "position", min: [0.1, 0.1, 0.9], max: [0.5, 0.5, 1.5], generation: "x" };
  it("gives a position three channels, a horizontal one two", () => {
    expect(channelsOf(hand).map((c) => c.channel)).toEqual(["LeftHand.x", "LeftHand.y", "LeftHand.z"]);
    expect(channelsOf(hand)[2]).toEqual({ channel: "LeftHand.z", min: 0.9, max: 1.5, axis: "z" });
    const pel = { ...hand, label: "Pelvis", horizontal_only: true };
    expect(channelsOf(pel).map((c) => c.channel)).toEqual(["Pelvis.x", "Pelvis.y"]);
    expect(channelsOf({ label: "V", kind: "scalar", min: 0, max: 2, generation: "sweep" })).toEqual([
      { channel: "V", min: 0, max: 2 },
    ]);
  });
  it("reads one number of a value", () => {
    expect(component(1.5)).toBe(1.5);
    expect(component([1, 2, 3], "y")).toBe(2);
    expect(component([1, null, 3], "y")).toBeNull();
    expect(component(null)).toBeNull();
    expect(component(undefined, "x")).toBeNull();
    expect(component([1, 2, 3])).toBeNull();
  });
  it("formats", () => {
    expect(fmt(1.23456)).toBe("1.23");
    expect(fmt(null)).toBe("–");
    expect(fmt(NaN)).toBe("–");
    expect(fmtVec([1, null, 3.333], 1)).toBe("(1.0, –, 3.3)");
    expect(fmtVec(2)).toBe("2.00");
  });
  it("picks round slider steps", () => {
    expect(sliderStep(0, 2)).toBeCloseTo(0.01);
    expect(sliderStep(0.9, 1.5)).toBeCloseTo(0.002);
    expect(sliderStep(-1, 1)).toBeCloseTo(0.01);
    expect(sliderStep(0, 700)).toBeCloseTo(5);
    expect(sliderStep(1, 1)).toBe(0.01);
    expect(clamp(5, 0, 2)).toBe(2);
    expect(clamp(-1, 0, 2)).toBe(0);
  });
});
