// The locks' fade (spec `lock_fade`), under the bodies' lock boxes: off, by steps (the
// strength falls linearly from 1 at `start` to 0 at `end`), or by performance (it
// begins once a reward term is satisfied in a fraction of an iteration's decisions,
// lasts `over`, and is done by `end` either way). A run whose locks faded out is
// evaluated, played and rendered without them.
import { h } from "../../dom";
import { DEFAULTS } from "../../spec.generated";
import type { SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { type Writable, errorSlot, setKey } from "./form";

const NEW_FADE = { start: 1_000_000, end: 3_000_000 };
const NEW_TRIGGER = { satisfied: 0.5 };

function fadeOf(spec: SpecDraft): Writable | undefined {
  return (spec as Writable).lock_fade as Writable | undefined;
}

function setFade(spec: SpecDraft, key: string, v: unknown): void {
  const fade = ((spec as Writable).lock_fade ??= {}) as Writable;
  setKey(fade, key, v);
}

/** Turn the fade on (by steps, from NEW_FADE) or off (the section goes). */
export function toggleFade(spec: SpecDraft, on: boolean): void {
  if (on) for (const [k, v] of Object.entries(NEW_FADE)) setFade(spec, k, v);
  else delete (spec as Writable).lock_fade;
}

/** Turn the performance trigger on (``term``, half of the fade's span as ``over``) or
 * off (a fade by steps again). */
export function toggleTrigger(spec: SpecDraft, on: boolean, term = ""): void {
  const fade = ((spec as Writable).lock_fade ??= { ...NEW_FADE }) as Writable;
  if (on) {
    setFade(spec, "when", { term, ...NEW_TRIGGER });
    const span = Number(fade.end ?? 0) - Number(fade.start ?? DEFAULTS.LockFade.start);
    setFade(spec, "over", span > 0 ? Math.round(span / 2) : undefined);
  } else {
    setFade(spec, "when", undefined);
    setFade(spec, "over", undefined);
  }
}

function row(label: string, ...body: HTMLElement[]): HTMLElement {
  return h("div", { class: "row wrap" }, h("label", { class: "lbl wide" }, label), ...body);
}

function triggerRows(spec: SpecDraft, ed: Editor, fade: Writable): HTMLElement[] {
  const when = fade.when as Writable | undefined | null;
  const names: string[] = []; // the reward terms of the latest valid check report
  const terms = h("datalist", { id: "fade-terms" });
  ed.onReport((report) => {
    names.splice(0, names.length, ...report.rewards.map((r) => r.name));
    terms.replaceChildren(...names.map((n) => h("option", { value: n })));
  });
  const toggle = ed.kit.checkbox(!!when, (checked) => toggleTrigger(spec, checked, names[0] ?? ""),
    { "data-testid": "fade-when" }, true);
  const rows = [row("trigger", h("label", { class: "check" }, toggle,
    "begin once a reward term is satisfied often enough"))];
  if (!when) return rows;
  const term = h("input", { type: "text", value: String(when.term ?? ""), class: "text",
    "data-testid": "fade-term", list: "fade-terms" });
  term.addEventListener("input", () => {
    (when as Writable).term = term.value;
    ed.kit.edited();
  });
  rows.push(
    row("reward term", ed.kit.field("lock_fade.when.term", term), terms),
    row("satisfied in (fraction)", ed.kit.num("lock_fade.when.satisfied", () => when.satisfied,
      (x) => { (when as Writable).satisfied = x; }, false, { "data-testid": "fade-satisfied" })),
    row("over (decisions)", ed.kit.num("lock_fade.over", () => fade.over, (x) => setFade(spec, "over", x), false,
      { "data-testid": "fade-over" })));
  return rows;
}

/** The fade's rows (a toggle, then start / end and the trigger when on). */
export function renderLockFade(spec: SpecDraft, ed: Editor): HTMLElement {
  const locked = Object.keys(spec.locks ?? {}).length > 0;
  const fade = fadeOf(spec);
  const toggle = ed.kit.checkbox(!!fade, (checked) => toggleFade(spec, checked), { "data-testid": "fade-on" }, true);
  const rows = [row("fade", h("label", { class: "check" }, toggle,
    locked ? "the locks fade out in training (eval, play: without locks)" : "the locks fade out in training (lock a body first)"))];
  if (fade) {
    rows.push(
      row("start (decisions)", ed.kit.num("lock_fade.start", () => fade.start, (x) => setFade(spec, "start", x), true,
        { placeholder: String(DEFAULTS.LockFade.start), "data-testid": "fade-start" })),
      row("end (decisions, strength 0)", ed.kit.num("lock_fade.end", () => fade.end, (x) => setFade(spec, "end", x),
        false, { "data-testid": "fade-end" })),
      ...triggerRows(spec, ed, fade));
  }
  return h("div", { class: "lock-fade", "data-section": "lock_fade" }, errorSlot("lock_fade"), ...rows);
}
