import { describe, expect, it } from "vitest";
import { FakeClock } from "./fakeclock";
import { KeyedThrottle } from "./throttle";

describe("KeyedThrottle", () => {
  it("sends at most once per interval per key and never loses the last value", () => {
    const clock = new FakeClock();
    const out: [string, number, number][] = [];
    const th = new KeyedThrottle<number>((k, v) => out.push([k, v, clock.t]), 50, clock);
    // a slider dragged for 1 s, one input event every 5 ms
    for (let i = 0; i <= 200; i++) {
      th.push("a", i);
      clock.advance(5);
    }
    clock.advance(100);
    expect(out.length).toBeGreaterThanOrEqual(20);
    expect(out.length).toBeLessThanOrEqual(22);
    for (let i = 1; i < out.length; i++) expect(out[i][2] - out[i - 1][2]).toBeGreaterThanOrEqual(50);
    expect(out[out.length - 1][1]).toBe(200);
    expect(clock.pending).toBe(0);
  });
  it("keeps keys apart, flushes and cancels", () => {
    const clock = new FakeClock();
    const out: [string, number][] = [];
    const th = new KeyedThrottle<number>((k, v) => out.push([k, v]), 50, clock);
    th.push("a", 1);
    th.push("b", 1);
    th.push("a", 2);
    th.push("a", 3);
    expect(out).toEqual([["a", 1], ["b", 1]]);
    th.flush();
    expect(out).toEqual([["a", 1], ["b", 1], ["a", 3]]);
    clock.advance(10);
    th.push("b", 5);
    th.cancel("b");
    clock.advance(200);
    expect(out.length).toBe(3);
    th.push("b", 6); // the interval has passed: at once
    expect(out[3]).toEqual(["b", 6]);
    th.push("b", 7);
    th.dispose();
    clock.advance(200);
    expect(out.length).toBe(4);
  });
});
