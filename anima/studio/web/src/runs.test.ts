import { describe, expect, it } from "vitest";
import { freeRunName, runStatusText, sourceName } from "./runs";

describe("a new run's default name", () => {
  it("is the spec's file name or the preset's name", () => {
    expect(sourceName("spec:gallop.yaml")).toBe("gallop");
    expect(sourceName("spec:sub/dir/gallop.yml")).toBe("gallop");
    expect(sourceName("preset:velocity-run")).toBe("velocity-run");
  });
  it("takes the first free counter", () => {
    expect(freeRunName("gallop", [])).toBe("gallop");
    expect(freeRunName("gallop", ["gallop", "hands"])).toBe("gallop-2");
    expect(freeRunName("gallop", ["gallop", "gallop-2", "gallop-4"])).toBe("gallop-3");
    expect(freeRunName("gallop", ["gallop-2"])).toBe("gallop");
  });
});

describe("a run's state", () => {
  const stopped = { status: "stopped" as const, finished: false };
  it("says finished for a run trained to the end, not stopped (0)", () => {
    expect(runStatusText({ status: "stopped", finished: true, returncode: 0 })).toBe("finished");
    expect(runStatusText({ status: "stopped", finished: true, returncode: null })).toBe("finished");
  });
  it("says stopped for a run a person stopped, that was killed, or that an earlier server ran", () => {
    expect(runStatusText({ ...stopped, returncode: 130 })).toBe("stopped");
    expect(runStatusText({ ...stopped, returncode: 143 })).toBe("stopped");
    expect(runStatusText({ ...stopped, returncode: -9 })).toBe("stopped");
    expect(runStatusText({ ...stopped, returncode: null })).toBe("stopped");
  });
  it("says failed with the exit code for a trainer that errored", () => {
    expect(runStatusText({ ...stopped, returncode: 2 })).toBe("failed (exit 2)");
  });
  it("says running while it runs", () => {
    expect(runStatusText({ status: "running", finished: false, returncode: null })).toBe("running");
  });
});
