// The perturbations section: random pushes (force, duration and interval ranges, the
// pushed bodies) and per-episode randomization of masses, friction and motor strength.
// A range is two number fields (min, max); emptying both removes the key (its
// default, or off); an emptied part (push, randomize) and then the section go.
import { h } from "../../dom";
import { DEFAULTS } from "../../spec.generated";
import type { SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { type Entered, type Writable, setKey } from "./form";

type Part = "push" | "randomize";
const RANDOMIZE_FIELDS = [
  ["mass", "mass (scale, per body)"],
  ["friction", "friction (scale)"],
  ["motor_strength", "motor strength (scale of torque limits, per joint)"],
] as const;
// what a new push starts from (the spec's force has no default)
const NEW_PUSH = { force: [100, 400] };

function part(spec: SpecDraft, name: Part) {
  const read = (): Writable | undefined => (spec.perturbations as Writable | undefined)?.[name] as Writable | undefined;
  const set = (key: string, v: unknown) => {
    const section = (spec.perturbations ??= {}) as Writable;
    const obj = (section[name] ??= {}) as Writable;
    setKey(obj, key, v);
    if (!Object.keys(obj).length) delete section[name];
    if (!Object.keys(section).length) delete spec.perturbations;
  };
  return { read, set };
}

/** Two number fields over a ``[min, max]`` value; both empty: ``set(undefined)``. */
function rangeFields(ed: Editor, path: string, get: () => unknown, set: (v: unknown) => void,
  placeholder?: readonly number[]): HTMLElement[] {
  const now = (): Entered[] => {
    const v = get();
    if (Array.isArray(v)) return [...v] as Entered[];
    return typeof v === "number" ? [v, v] : [undefined, undefined];
  };
  const write = (k: number, x: Entered) => {
    const pair = now();
    pair[k] = x;
    set(pair.every((p) => p === undefined || p === null) ? undefined : pair.map((p) => (p === undefined ? null : p)));
  };
  return [0, 1].flatMap((k) => [h("label", { class: "lbl" }, k ? "max" : "min"),
    ed.kit.num(`${path}[${k}]`, () => now()[k], (x) => write(k, x), true,
      placeholder ? { placeholder: String(placeholder[k]) } : {})]);
}

function row(label: string, ...body: HTMLElement[]): HTMLElement {
  return h("div", { class: "row wrap" }, h("label", { class: "lbl wide" }, label), ...body);
}

function pushRows(spec: SpecDraft, ed: Editor): HTMLElement[] {
  const push = part(spec, "push");
  const on = push.read() !== undefined;
  const toggle = ed.kit.checkbox(on, (checked) => {
    if (checked) for (const [k, v] of Object.entries(NEW_PUSH)) push.set(k, v);
    else for (const k of Object.keys(push.read() ?? {})) push.set(k, undefined);
  }, { "data-testid": "push-on" }, true);
  const rows = [row("push", h("label", { class: "check" }, toggle, "random pushes in training"))];
  if (!on) return rows;
  const p = push.read()!;
  const d = DEFAULTS.Push;
  rows.push(
    row("force (N)", ...rangeFields(ed, "perturbations.push.force", () => p.force, (v) => push.set("force", v))),
    row("duration (s)", ...rangeFields(ed, "perturbations.push.duration", () => p.duration,
      (v) => push.set("duration", v), d.duration)),
    row("interval (s)", ...rangeFields(ed, "perturbations.push.interval", () => p.interval,
      (v) => push.set("interval", v), d.interval)));
  const root = ed.ref.character?.root ?? "the root";
  const chosen = new Set(Array.isArray(p.bodies) ? (p.bodies as string[]) : []);
  const boxes = (ed.ref.character?.bodies ?? []).map((body) => h("label", { class: "check" },
    ed.kit.checkbox(chosen.has(body), (checked) => {
      if (checked) chosen.add(body);
      else chosen.delete(body);
      const order = (ed.ref.character?.bodies ?? []).filter((b) => chosen.has(b));
      push.set("bodies", order.length ? order : undefined);
    }, { "data-testid": `push-body-${body}` }), body));
  rows.push(row(`bodies (none: ${root})`, ed.kit.field("perturbations.push.bodies", h("span", {}, ...boxes))));
  return rows;
}

function randomizeRows(spec: SpecDraft, ed: Editor): HTMLElement[] {
  const rand = part(spec, "randomize");
  return RANDOMIZE_FIELDS.map(([key, label]) => row(label, ...rangeFields(ed, `perturbations.randomize.${key}`,
    () => rand.read()?.[key], (v) => rand.set(key, v), [1, 1])));
}

export function renderPerturbations(spec: SpecDraft, ed: Editor): HTMLElement {
  const hint = h("div", { class: "hint" }, "training only; empty ranges: off. "
    + "anima eval --push F measures the fall rate under pushes.");
  return ed.kit.section("Perturbations: pushes and randomization", "perturbations", hint,
    ...pushRows(spec, ed), ...randomizeRows(spec, ed));
}
