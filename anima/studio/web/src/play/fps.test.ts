import { describe, expect, it } from "vitest";
import { FpsMeter } from "./fps";

describe("FpsMeter", () => {
  it("measures arrivals over its window", () => {
    const m = new FpsMeter(1000);
    expect(m.rate(0)).toBe(0);
    for (let i = 0; i < 100; i++) m.tick(i * 25); // 40 /s for 2.5 s
    expect(m.rate(99 * 25)).toBeCloseTo(40, 5);
    expect(m.count).toBeLessThanOrEqual(41);
    expect(m.rate(99 * 25 + 5000)).toBe(0); // stopped: the window empties
    m.tick(0);
    m.reset();
    expect(m.count).toBe(0);
  });
});
