import { describe, expect, it } from "vitest";
import { SliderModel, USER_HOLD_MS } from "./rows";

describe("SliderModel", () => {
  it("offers the item's range, widened to what the simulation shows", () => {
    const m = new SliderModel(-1, 1);
    expect([m.lo, m.hi]).toEqual([-1, 1]);
    expect(m.include(0.5)).toBe(false);
    expect(m.include(null)).toBe(false);
    expect(m.include(NaN)).toBe(false);
    expect(m.include(3)).toBe(true);
    expect(m.hi).toBeCloseTo(3.2);
    expect(m.include(-2)).toBe(true);
    expect(m.lo).toBeCloseTo(-2 - 0.42);
    const flat = new SliderModel(0, 0); // a horizontal item's z
    expect([flat.lo, flat.hi]).toEqual([-0.5, 0.5]);
  });
  it("follows the target unless the person is using it", () => {
    const m = new SliderModel(0, 2);
    expect(m.follows(0, false)).toBe(true);
    m.touch(1000);
    expect(m.follows(1000 + USER_HOLD_MS / 2, false)).toBe(false);
    expect(m.follows(1001 + USER_HOLD_MS, false)).toBe(true);
    expect(m.follows(1e6, true)).toBe(false);
  });
});

describe("SliderModel on a step grid", () => {
  it("widens in whole steps from min, so min and max stay on the grid", () => {
    const m = new SliderModel(1.14, 1.74, 0.002);
    expect(m.include(0.87)).toBe(true);
    const k = (1.14 - m.lo) / 0.002;
    expect(Math.abs(k - Math.round(k))).toBeLessThan(1e-6);
    expect(m.lo).toBeLessThanOrEqual(0.87);
    expect(m.include(2.0)).toBe(true);
    const j = (m.hi - 1.14) / 0.002;
    expect(Math.abs(j - Math.round(j))).toBeLessThan(1e-6);
    expect(m.hi).toBeGreaterThanOrEqual(2.0);
  });
});
