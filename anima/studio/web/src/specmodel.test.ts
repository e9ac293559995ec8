import { describe, expect, it } from "vitest";
import type { CheckReport } from "./apitypes";
import {
  type RewardRow, type SpecDraft, applyInitialPose, characterInWorkspace, characterName, characterRef, cleanSpec,
  contactsOf, setContact, clone, fieldForError, joinPath, libraryRef, locksOf, parsePath, rebaseCharacter,
  rewardRows, setErrorReward, setLock, setSymmetry, symmetryOf,
} from "./specmodel";

// The YAML form of presets/velocity-run.yaml as the server's /api/presets returns it.
const VELOCITY: SpecDraft = {
  character: "walker",
  realtime_info: [{
    label: "CoMVelX", min: 0.0, max: 3.0, generation: "sweep", period_s: 10.0,
    error_reward: { tol_min: 0.04, tol_max: 2.0, priority: 0.4 },
  }],
  rewards: [{ label: "HeadHeightRelFeet", objective: "maximize", tol_min: 0.0, tol_max: 2.0, priority: 0.1 }],
  training: { preset: "fast" },
};

describe("error path -> field", () => {
  const fields = ["rewards", "rewards[1].tol_max", "rewards[1].tol_min", "locks", "locks.pelvis",
    "realtime_positions[0].max[1]", "initial_pose", "scene.type", "symmetry", "symmetry.thighs"];
  it("finds the exact field", () => {
    expect(fieldForError("rewards[1].tol_max", fields)).toBe("rewards[1].tol_max");
    expect(fieldForError("realtime_positions[0].max[1]", fields)).toBe("realtime_positions[0].max[1]");
  });
  it("falls back to the nearest enclosing field", () => {
    expect(fieldForError("locks.pelvis[0]", fields)).toBe("locks.pelvis");
    expect(fieldForError("initial_pose.left_knee", fields)).toBe("initial_pose");
    expect(fieldForError("symmetry.tail", fields)).toBe("symmetry");
    expect(fieldForError("rewards[3].priority", fields)).toBe("rewards");
  });
  it("gives null for the file as a whole or an unknown section", () => {
    expect(fieldForError("", fields)).toBeNull();
    expect(fieldForError("plugins[0]", fields)).toBeNull();
  });
  it("parses and joins paths as anima.spec does", () => {
    expect(parsePath("rewards[1].tol_max")).toEqual(["rewards", 1, "tol_max"]);
    expect(parsePath("realtime_positions[0].max[2]")).toEqual(["realtime_positions", 0, "max", 2]);
    for (const p of ["rewards[1].tol_max", "a.b.c", "x[0][1]", "locks.pelvis[0]"]) expect(joinPath(parsePath(p))).toBe(p);
  });
});

// What POST /api/check answers for VELOCITY (anima.spec.check_report), the parts the
// rewards list reads.
const VELOCITY_REPORT: CheckReport = {
  obs_dim: 77, action_dim: 22, full_action_dim: 42,
  rewards: [
    { name: "HeadHeightRelFeet", label: "HeadHeightRelFeet", objective: "maximize", tol_min: 0.0, tol_max: 2.0, priority: 0.1, auto: false },
    { name: "CoMVelXError", label: "CoMVelX", objective: "minimize", tol_min: 0.04, tol_max: 2.0, priority: 0.4, auto: true },
  ],
  realtime_info: [{ label: "CoMVelX", min: 0.0, max: 3.0, generation: "sweep", period_s: 10.0 }],
  realtime_positions: [],
  warnings: [],
};

const terms = (rows: RewardRow[]) => rows.map((r) => [r.path, r.term?.name ?? null]);

describe("reward rows", () => {
  it("pairs each manual reward and each real-time item's auto term with the report's term", () => {
    const rows = rewardRows(VELOCITY, VELOCITY_REPORT);
    expect(terms(rows)).toEqual([["rewards[0]", "HeadHeightRelFeet"], ["realtime_info[0].error_reward", "CoMVelXError"]]);
    expect(rows[1].place).toEqual({ kind: "auto", section: "realtime_info", index: 0 });
    expect(rows[1].term).toMatchObject({ objective: "minimize", tol_min: 0.04, priority: 0.4 });
  });
  it("puts the positions' auto terms after the scalars', as the report lists them", () => {
    const spec = {
      realtime_info: [{ label: "CoMVelX", min: 0, max: 1 }],
      realtime_positions: [{ label: "LeftHand", min: [0, 0, 0], max: [1, 1, 1] }],
    };
    const report: CheckReport = {
      ...VELOCITY_REPORT,
      rewards: [
        { name: "CoMVelXError", label: "CoMVelX", objective: "minimize", tol_min: 0.2, tol_max: 2.0, priority: 0.3, auto: true },
        { name: "LeftHandError", label: "LeftHand", objective: "minimize", tol_min: 0.2, tol_max: 2.0, priority: 0.3, auto: true },
      ],
      realtime_info: [{ label: "CoMVelX", min: 0, max: 1 }],
      realtime_positions: [{ label: "LeftHand", min: [0, 0, 0], max: [1, 1, 1] }],
    };
    expect(terms(rewardRows(spec, report))).toEqual([
      ["realtime_info[0].error_reward", "CoMVelXError"], ["realtime_positions[0].error_reward", "LeftHandError"]]);
  });
  it("has a row but no term for what the report does not cover yet", () => {
    const spec = clone(VELOCITY);
    spec.realtime_positions = [{ label: "LeftHand", min: [0, 0, 0], max: [1, 1, 1] }];
    spec.rewards!.push({ label: "CoMVelX", objective: "maximize", tol_min: 0, tol_max: 1, priority: 0.1 });
    expect(terms(rewardRows(spec, VELOCITY_REPORT))).toEqual([["rewards[0]", "HeadHeightRelFeet"],
      ["rewards[1]", null], ["realtime_info[0].error_reward", "CoMVelXError"], ["realtime_positions[0].error_reward", null]]);
    expect(terms(rewardRows(VELOCITY, null))).toEqual([["rewards[0]", null], ["realtime_info[0].error_reward", null]]);
  });
  it("drops a term whose place now holds another label (the spec changed since the check)", () => {
    const spec = clone(VELOCITY);
    spec.realtime_info![0].label = "CoMVelY";
    spec.rewards![0].label = "CoMVelX";
    expect(terms(rewardRows(spec, VELOCITY_REPORT))).toEqual([["rewards[0]", null], ["realtime_info[0].error_reward", null]]);
  });
  it("vanishes with its item", () => {
    const spec = clone(VELOCITY);
    spec.realtime_info!.splice(0, 1);
    expect(terms(rewardRows(spec, VELOCITY_REPORT))).toEqual([["rewards[0]", "HeadHeightRelFeet"]]);
  });
  it("edits the item's error_reward; clearing every value drops it", () => {
    const spec: SpecDraft = { realtime_info: [{ label: "CoMVelX", min: 0, max: 1 }] };
    setErrorReward(spec, "realtime_info", 0, "tol_max", 3);
    expect(spec.realtime_info![0].error_reward).toEqual({ tol_max: 3 });
    setErrorReward(spec, "realtime_info", 0, "tol_max", null);
    expect("error_reward" in spec.realtime_info![0]).toBe(false);
  });
});

describe("symmetry", () => {
  it("S and A of a pair are mutually exclusive", () => {
    const spec: any = {};
    setSymmetry(spec, "thighs", "S", true);
    expect(symmetryOf(spec, "thighs")).toBe("S");
    setSymmetry(spec, "thighs", "A", true);
    expect(symmetryOf(spec, "thighs")).toBe("A");
    expect(spec.symmetry).toEqual({ thighs: "A" });
    setSymmetry(spec, "thighs", "S", false); // unchecking the other one changes nothing
    expect(symmetryOf(spec, "thighs")).toBe("A");
    setSymmetry(spec, "thighs", "A", false);
    expect(symmetryOf(spec, "thighs")).toBe("none");
    expect("symmetry" in spec).toBe(false);
  });
  it("reads lower case and none", () => {
    expect(symmetryOf({ symmetry: { arms: "s", feet: "none" } }, "arms")).toBe("S");
    expect(symmetryOf({ symmetry: { arms: "s", feet: "none" } }, "feet")).toBe("none");
  });
});

describe("locks", () => {
  it("R and T per body in canonical order; empty drops the body and the section", () => {
    const spec: any = {};
    setLock(spec, "pelvis", "translation", true);
    setLock(spec, "pelvis", "rotation", true);
    expect(spec.locks).toEqual({ pelvis: ["rotation", "translation"] });
    expect(locksOf({ locks: { spine: ["R"] } }, "spine")).toEqual(new Set(["rotation"]));
    setLock(spec, "pelvis", "rotation", false);
    setLock(spec, "pelvis", "translation", false);
    expect("locks" in spec).toBe(false);
  });
});

describe("spec state <-> YAML form", () => {
  it("a server YAML form passes through unchanged", () => {
    expect(cleanSpec(clone(VELOCITY))).toEqual(VELOCITY);
  });
  it("drops empty sections and empty error_reward, keeps wrong values for the server", () => {
    const state: any = { ...clone(VELOCITY), realtime_positions: [], locks: {}, physics: {}, training: undefined };
    state.realtime_info[0].error_reward = {};
    state.rewards[0].tol_min = null;
    const out = cleanSpec(state);
    expect(Object.keys(out).sort()).toEqual(["character", "realtime_info", "rewards"]);
    expect("error_reward" in out.realtime_info![0]).toBe(false);
    expect(out.rewards![0].tol_min).toBeNull();
  });
  it("keeps an empty inline initial pose (every DoF at 0)", () => {
    expect(cleanSpec({ initial_pose: {}, rewards: [] })).toEqual({ initial_pose: {} });
  });
  it("round-trips through JSON", () => {
    expect(JSON.parse(JSON.stringify(cleanSpec(VELOCITY)))).toEqual(VELOCITY);
  });
});

describe("initial pose", () => {
  it("a built-in pose by name (stand is the default)", () => {
    const spec: any = { initial_pose: "crouch" };
    applyInitialPose(spec, { kind: "builtin", name: "stand" });
    expect("initial_pose" in spec).toBe(false);
    applyInitialPose(spec, { kind: "builtin", name: "crouch" });
    expect(spec.initial_pose).toBe("crouch");
  });
  it("a saved pose names the workspace library, relative to the spec's folder", () => {
    const spec: any = {};
    applyInitialPose(spec, { kind: "saved", name: "lunge", pose: { spine_flex: 10 } }, "x.yaml");
    expect(spec).toEqual({ poses: "../poses/_library.yaml", initial_pose: "lunge" });
    expect(libraryRef("sub/y.yaml")).toBe("../../poses/_library.yaml");
  });
  it("a saved pose goes into the spec's own poses mapping when it has one", () => {
    const spec: any = { poses: { mine: { spine_flex: 1 } } };
    applyInitialPose(spec, { kind: "saved", name: "lunge", pose: { spine_flex: 10 } }, "x.yaml");
    expect(spec.poses).toEqual({ mine: { spine_flex: 1 }, lunge: { spine_flex: 10 } });
    expect(spec.initial_pose).toBe("lunge");
  });
  it("an unsaved pose is inline angles", () => {
    const spec: any = {};
    applyInitialPose(spec, { kind: "inline", pose: { spine_flex: 5 } });
    expect(spec.initial_pose).toEqual({ spine_flex: 5 });
  });
});

describe("ground contacts", () => {
  const ok = ["right_foot", "left_foot"];
  it("defaults to the character's ground_ok; back to it drops the list", () => {
    const spec: any = { termination: { max_seconds: 5 } };
    expect(contactsOf(spec, ok)).toEqual(new Set(ok));
    setContact(spec, "left_hand", true, ok);
    expect(spec.termination).toEqual({ max_seconds: 5, allowed_contacts: ["left_foot", "left_hand", "right_foot"] });
    setContact(spec, "left_hand", false, ok);
    expect(spec.termination).toEqual({ max_seconds: 5 });
    setContact({}, "left_foot", true, ok);
  });
  it("drops an emptied termination section", () => {
    const spec: any = {};
    setContact(spec, "left_foot", false, ok);
    expect(spec.termination).toEqual({ allowed_contacts: ["right_foot"] });
    setContact(spec, "left_foot", true, ok);
    expect("termination" in spec).toBe(false);
  });
});

describe("a workspace character, named from the spec's folder", () => {
  // [workspace path, spec path inside specs/, the spec's character:]
  const cases: [string, string, string][] = [
    ["robots/dog.yaml", "run.yaml", "../robots/dog.yaml"],
    ["robots/dog.yaml", "deep/er/run.yaml", "../../../robots/dog.yaml"],
    ["specs/dog.yaml", "run.yaml", "dog.yaml"],
    ["specs/deep/dog.yml", "deep/run.yaml", "dog.yml"],
    ["specs/dog.yaml", "deep/run.yaml", "../dog.yaml"],
    ["specs/other/dog.yaml", "deep/run.yaml", "../other/dog.yaml"],
    ["dog.yaml", "", "../dog.yaml"],
  ];
  it("is written relative to the spec and read back to the workspace path", () => {
    for (const [file, spec, ref] of cases) {
      expect(characterRef(file, spec)).toBe(ref);
      expect(characterInWorkspace(ref, spec)).toBe(file);
    }
    expect(characterInWorkspace("./x/../robots/dog.yaml", "run.yaml")).toBe("specs/robots/dog.yaml");
  });
  it("leaves bundled names as they are; a path leading out is null", () => {
    expect(characterRef("humanoid", "deep/run.yaml")).toBe("humanoid");
    expect(characterInWorkspace("humanoid", "deep/run.yaml")).toBe("humanoid");
    expect(characterInWorkspace("../../dog.yaml", "run.yaml")).toBeNull();
    expect(characterInWorkspace("/etc/dog.yaml", "run.yaml")).toBeNull();
  });
  it("is what the character routes are asked for (the path itself when it leads out)", () => {
    expect(characterName({ character: "../robots/dog.yaml" }, "run.yaml")).toBe("robots/dog.yaml");
    expect(characterName({}, "run.yaml")).toBe("walker");
    expect(characterName({ character: "../../dog.yaml" }, "run.yaml")).toBe("../../dog.yaml");
  });
  it("keeps naming the same file when the spec is to be saved elsewhere", () => {
    const spec: SpecDraft = { character: "../robots/dog.yaml" };
    expect(rebaseCharacter(spec, "run.yaml", "boats/run.yaml")).toBe(true);
    expect(spec.character).toBe("../../robots/dog.yaml");
    expect(rebaseCharacter(spec, "boats/run.yaml", "boats/other.yaml")).toBe(false);
    expect(rebaseCharacter(spec, "boats/run.yaml", "run.yaml")).toBe(true);
    expect(spec.character).toBe("../robots/dog.yaml");
    const bundled: SpecDraft = { character: "humanoid" };
    expect(rebaseCharacter(bundled, "run.yaml", "boats/run.yaml")).toBe(false);
    expect(bundled.character).toBe("humanoid");
  });
});
