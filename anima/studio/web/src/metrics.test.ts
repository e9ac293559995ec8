import { describe, expect, it } from "vitest";
import { chartKeys, formatDuration, polylinePoints, reduceMetrics } from "./metrics";

const row = (step: number, extra: Record<string, unknown> = {}) => ({
  step, wall_time: 1.0, elapsed_s: 2.0,
  "Environment/Cumulative Reward": step / 100, "Policy/Entropy": 3.0, "Policy/Learning Rate": 3e-4,
  "Rewards/CoMVelXError": 0.1, "Rewards/CoMVelXError/satisfied": 0.5, "Tracking/CoMVelX": 0.9,
  ...extra,
});

describe("metrics rows -> series", () => {
  it("adds a point per numeric value with its step", () => {
    const s = reduceMetrics({}, { rows: [row(64), row(128)] });
    expect(s["Policy/Entropy"]).toEqual({ x: [64, 128], y: [3, 3] });
    expect(s["Environment/Cumulative Reward"].y).toEqual([0.64, 1.28]);
    expect("wall_time" in s).toBe(false); // not a curve
  });
  it("skips nulls and rows without a step, appends, and starts over on reset", () => {
    let s = reduceMetrics({}, { rows: [row(64, { "Environment/Cumulative Reward": null }), { error: "unreadable row" }] });
    expect("Environment/Cumulative Reward" in s).toBe(false);
    const before = s;
    s = reduceMetrics(s, { rows: [row(128)] });
    expect(s["Policy/Entropy"].x).toEqual([64, 128]);
    expect(before["Policy/Entropy"].x).toEqual([64]); // not mutated
    s = reduceMetrics(s, { rows: [row(64)], reset: true });
    expect(s["Policy/Entropy"].x).toEqual([64]);
  });
  it("orders the charts: main curves, each term with its satisfied fraction, tracking", () => {
    const s = reduceMetrics({}, { rows: [row(64, { "Rewards/Head": 0.2, "Rewards/Head/satisfied": 0, "Environment/Episode Length": 40 })] });
    expect(chartKeys(s)).toEqual([
      "Environment/Cumulative Reward", "Environment/Episode Length", "Policy/Entropy", "Policy/Learning Rate",
      "Rewards/CoMVelXError", "Rewards/CoMVelXError/satisfied", "Rewards/Head", "Rewards/Head/satisfied",
      "Tracking/CoMVelX",
    ]);
  });
  it("formats durations and draws polylines", () => {
    expect(formatDuration(65)).toBe("1m05s");
    expect(formatDuration(3720)).toBe("1h02m");
    expect(formatDuration(Infinity)).toBe("?");
    expect(polylinePoints({ x: [0, 10], y: [0, 1] }, 100, 50, 0)).toBe("0.0,50.0 100.0,0.0");
    expect(polylinePoints({ x: [], y: [] }, 100, 50)).toBe("");
  });
});
