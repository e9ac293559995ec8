import { describe, expect, it } from "vitest";
import type { SpecDraft } from "../../specmodel";
import { toggleFade, toggleTrigger } from "./lockfade";

describe("lock fade", () => {
  it("turns on by steps, gains and loses a trigger, and goes", () => {
    const spec: SpecDraft = { character: "walker", locks: { head: ["rotation"] } };
    toggleFade(spec, true);
    expect(spec.lock_fade).toEqual({ start: 1_000_000, end: 3_000_000 });
    toggleTrigger(spec, true, "CoMVelXError");
    expect(spec.lock_fade).toEqual({ start: 1_000_000, end: 3_000_000, over: 1_000_000,
      when: { term: "CoMVelXError", satisfied: 0.5 } });
    toggleTrigger(spec, false);
    expect(spec.lock_fade).toEqual({ start: 1_000_000, end: 3_000_000 });
    toggleFade(spec, false);
    expect("lock_fade" in spec).toBe(false);
    expect(spec.locks).toEqual({ head: ["rotation"] });
  });
});
