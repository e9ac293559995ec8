// The settings sections: physics, termination and training. Empty fields are left out
// of the spec (their defaults, shown as placeholders, apply); an emptied section goes.
import { h } from "../../dom";
import { CHOICES, DEFAULTS } from "../../spec.generated";
import { parseNumber, type SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { type Entered, setKey } from "./form";

const PHYSICS_FIELDS = ["sim_dt", "ctrl_dt", "reset_noise_deg"] as const;
// the trainer's settings shown as number fields (their defaults are the trainer's)
const TRAINING_FIELDS = ["steps", "envs", "seed", "learning_rate", "entropy_coef", "batch_size", "buffer_size",
  "epochs", "unroll", "gamma", "gae_lambda", "clip_epsilon"] as const;
type Section = "physics" | "termination" | "training";

/** The spec's ``section`` mapping (made when missing), and a setter of one of its keys
 * that drops the section once it is empty. */
function sectionOf(spec: SpecDraft, section: Section) {
  const get = (): Record<string, unknown> => (spec[section] ??= {}) as Record<string, unknown>;
  const set = (key: string, v: unknown) => {
    setKey(get(), key, v);
    if (!Object.keys(get()).length) delete spec[section];
  };
  return { read: (key: string) => (spec[section] as Record<string, unknown> | undefined)?.[key], set };
}

function settingRow(label: string, ...input: HTMLElement[]): HTMLElement {
  return h("div", { class: "row" }, h("label", { class: "lbl wide" }, label), ...input);
}

export function renderPhysics(spec: SpecDraft, ed: Editor): HTMLElement {
  const physics = sectionOf(spec, "physics");
  const backend = ed.kit.choice("physics.backend", CHOICES.Physics.backend, spec.physics?.backend ?? DEFAULTS.Physics.backend,
    (v) => physics.set("backend", v === DEFAULTS.Physics.backend ? undefined : v));
  return ed.kit.section("Physics", "physics",
    ...PHYSICS_FIELDS.map((k) => settingRow(k, ed.kit.num(`physics.${k}`, () => physics.read(k), (v) => physics.set(k, v),
      true, { placeholder: String(DEFAULTS.Physics[k]) }))),
    settingRow("backend", backend));
}

function headBelowFields(spec: SpecDraft, ed: Editor): HTMLElement[] {
  const termination = sectionOf(spec, "termination");
  const never = spec.termination?.head_below === null;
  const box = ed.kit.checkbox(never, (checked) => termination.set("head_below", checked ? null : undefined),
    { "data-testid": "term-head-never" }, true);
  const value = never ? h("span", { class: "hint" }, "never")
    : ed.kit.num("termination.head_below", () => termination.read("head_below"), (v) => termination.set("head_below", v),
      true, { placeholder: String(DEFAULTS.Termination.head_below) });
  return [value, h("label", { class: "check" }, box, "never")];
}

export function renderTermination(spec: SpecDraft, ed: Editor): HTMLElement {
  const termination = sectionOf(spec, "termination");
  const groundContact = ed.kit.checkbox(spec.termination?.ground_contact !== false,
    (checked) => termination.set("ground_contact", checked ? undefined : false));
  return ed.kit.section("Termination", "termination",
    settingRow("head_below", ...headBelowFields(spec, ed)),
    settingRow("ground_contact", ed.kit.field("termination.ground_contact", groundContact)),
    settingRow("max_seconds", ed.kit.num("termination.max_seconds", () => termination.read("max_seconds"),
      (v) => termination.set("max_seconds", v), true, { placeholder: String(DEFAULTS.Termination.max_seconds) })));
}

/** "64, 64" -> [64, 64] (each as parseNumber reads it); empty -> undefined (the default). */
function layerSizes(text: string): Entered[] | undefined {
  const t = text.trim();
  return t ? t.split(/[\s,]+/).filter(Boolean).map(parseNumber) : undefined;
}

function trainingChoices(spec: SpecDraft, ed: Editor): HTMLElement[] {
  const training = sectionOf(spec, "training");
  const preset = ed.kit.choice("training.preset", CHOICES.Training.preset, spec.training?.preset ?? DEFAULTS.Training.preset,
    (v) => training.set("preset", v), { attrs: { "data-testid": "training-preset" } });
  const hidden = h("input", { type: "text", placeholder: "e.g. 64, 64", class: "num wide",
    value: Array.isArray(spec.training?.hidden) ? spec.training!.hidden!.join(", ") : "" });
  hidden.addEventListener("input", () => { training.set("hidden", layerSizes(hidden.value)); ed.kit.edited(); });
  const normalize = ed.kit.choice("training.normalize", [["", "default"], ["true", "true"], ["false", "false"]],
    spec.training?.normalize === undefined ? "" : String(spec.training.normalize),
    (v) => training.set("normalize", v === "" ? undefined : v === "true"));
  return [h("label", { class: "lbl wide" }, "preset"), preset, h("label", { class: "lbl" }, "hidden"),
    ed.kit.field("training.hidden", hidden), h("label", { class: "lbl" }, "normalize"), normalize];
}

export function renderTraining(spec: SpecDraft, ed: Editor): HTMLElement {
  const training = sectionOf(spec, "training");
  return ed.kit.section("Training", "training",
    h("div", { class: "row" }, ...trainingChoices(spec, ed)),
    h("div", { class: "row wrap" }, ...TRAINING_FIELDS.map((k) => h("span", { class: "opt" },
      ...ed.kit.labelledNum(k, `training.${k}`, () => training.read(k), (v) => training.set(k, v), true,
        { placeholder: "default" })))));
}
