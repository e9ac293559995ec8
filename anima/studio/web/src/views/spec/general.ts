// Character and scene: the character, the scene type and its options, the initial pose.
import { h } from "../../dom";
import { applyInitialPose, characterName, characterRef, type SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { errorSlot, setKey } from "./form";

/** The options of a select: ``known``, with ``value`` first when it is not among them. */
function withValue(known: string[], value: string): string[] {
  return known.includes(value) ? known : [value, ...known];
}

/** The character picker: the bundled characters and the workspace's descriptors, by
 * their paths from the workspace's root; the spec names a descriptor relative to its
 * own folder. */
function characterField(spec: SpecDraft, ed: Editor): HTMLElement {
  const name = characterName(spec, ed.specPath());
  return ed.kit.choice("character", withValue(ed.ref.characters, name), name, (v) => {
    spec.character = characterRef(v, ed.specPath());
    void ed.loadCharacter().then(() => ed.kit.edited(true));
  }, { label: "character", attrs: { "data-testid": "character-select" } });
}

function sceneType(spec: SpecDraft): string {
  return typeof spec.scene === "string" ? spec.scene : (spec.scene?.type ?? "flat");
}

function sceneFields(spec: SpecDraft, ed: Editor): HTMLElement[] {
  const type = sceneType(spec);
  const typeSelect = ed.kit.choice("scene.type", withValue(Object.keys(ed.ref.scenes), type), type, (v) => {
    if (v === "flat") delete spec.scene;
    else spec.scene = { type: v };
  }, { structural: true, label: "scene" });
  const options = h("span", { class: "inline-fields" });
  for (const [opt, def] of Object.entries(ed.ref.scenes[type] ?? {})) {
    const get = () => (typeof spec.scene === "object" ? spec.scene?.[opt] : undefined);
    options.append(h("span", { class: "opt" }, ...ed.kit.labelledNum(opt, `scene.${opt}`, get, (v) => {
      if (typeof spec.scene !== "object" || !spec.scene) spec.scene = { type };
      setKey(spec.scene, opt, v);
    }, true, { placeholder: String(def) })));
  }
  return [typeSelect, options];
}

/** The initial pose's options: "builtin:NAME", "spec:NAME" (the spec's own poses),
 * "saved:NAME", "inline:" (angles in the spec), "other:NAME" (unknown); and the current one. */
function poseOptions(spec: SpecDraft, ed: Editor): { options: [string, string][]; current: string } {
  const pose = spec.initial_pose;
  const builtin = Object.keys(ed.ref.character?.poses ?? { stand: {} });
  const fromSpec = spec.poses && typeof spec.poses === "object" ? Object.keys(spec.poses) : [];
  const options: [string, string][] = builtin.map((n) => [`builtin:${n}`, `${n} (built-in)`]);
  for (const n of fromSpec) options.push([`spec:${n}`, `${n} (this spec's poses)`]);
  for (const n of Object.keys(ed.ref.savedPoses)) options.push([`saved:${n}`, `${n} (saved)`]);
  if (pose && typeof pose === "object") {
    options.push(["inline:", "(inline angles)"]);
    return { options, current: "inline:" };
  }
  if (typeof pose !== "string") return { options, current: "builtin:stand" };
  const current = fromSpec.includes(pose) ? `spec:${pose}`
    : typeof spec.poses === "string" && ed.ref.savedPoses[pose] ? `saved:${pose}`
      : builtin.includes(pose) ? `builtin:${pose}` : `other:${pose}`;
  if (current.startsWith("other:")) options.push([current, pose]);
  return { options, current };
}

function initialPoseField(spec: SpecDraft, ed: Editor): HTMLElement {
  const { options, current } = poseOptions(spec, ed);
  return ed.kit.choice("initial_pose", options, current, (value) => {
    const cut = value.indexOf(":");
    const [kind, name] = [value.slice(0, cut), value.slice(cut + 1)];
    if (kind === "builtin") applyInitialPose(spec, { kind: "builtin", name }, ed.specPath());
    else if (kind === "saved") applyInitialPose(spec, { kind: "saved", name, pose: ed.ref.savedPoses[name] }, ed.specPath());
    else if (kind === "spec") spec.initial_pose = name;
  }, { structural: true, label: "initial pose" });
}

export function renderGeneral(spec: SpecDraft, ed: Editor): HTMLElement {
  return ed.kit.section("Character and scene", "character",
    h("div", { class: "row" }, characterField(spec, ed), ...sceneFields(spec, ed)),
    h("div", { class: "row" }, initialPoseField(spec, ed),
      h("button", { "data-testid": "edit-pose", onclick: () => ed.showTab("pose") }, "Pose editor…"),
      typeof spec.poses === "string" ? h("span", { class: "hint", "data-path": "poses" }, `poses: ${spec.poses}`) : null,
      errorSlot("poses")));
}
