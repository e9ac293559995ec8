// The real-time items: scalars (realtime_info) and positions (realtime_positions), each
// with its generation and a hint naming the auto error term the server derives for it.
import type { ReportTerm } from "../../apitypes";
import { h } from "../../dom";
import { CHOICES, DEFAULTS, type RealtimePosition } from "../../spec.generated";
import {
  type Draft, type RealtimeDraft, type RealtimeSection, type SpecDraft, newRealtimeInfo, newRealtimePosition, rewardRows,
} from "../../specmodel";
import type { Editor } from "./editor";
import { setKey } from "./form";

const GENERATION_DEFAULT = DEFAULTS.RealtimeInfo.generation;
// the generation that reads each timing field, and the field's default
const TIMINGS = [
  { generation: "sweep", key: "period_s", placeholder: String(DEFAULTS.RealtimeInfo.period_s) },
  { generation: "random_during_episode", key: "interval_s", placeholder: String(DEFAULTS.RealtimeInfo.interval_s) },
] as const;

/** The generation select and the timing field that generation reads. */
function generationFields(path: string, it: RealtimeDraft, ed: Editor): HTMLElement[] {
  const timing = h("span", { class: "inline-fields" });
  const fill = () => {
    timing.innerHTML = "";
    for (const t of TIMINGS) {
      if ((it.generation ?? GENERATION_DEFAULT) !== t.generation) continue;
      timing.append(...ed.kit.labelledNum(t.key, `${path}.${t.key}`, () => it[t.key], (v) => setKey(it, t.key, v),
        true, { placeholder: t.placeholder }));
    }
  };
  const generation = ed.kit.choice(`${path}.generation`, CHOICES.RealtimeInfo.generation,
    it.generation ?? GENERATION_DEFAULT, (v) => {
      it.generation = v;
      for (const t of TIMINGS) if (v !== t.generation) delete it[t.key];
      fill();
    });
  fill();
  return [generation, timing];
}

function hintText(term: ReportTerm | null): string {
  if (!term) return "→ its auto error term: shown once the spec checks valid";
  return `→ ${term.name}: tol ${term.tol_min}…${term.tol_max}, priority ${term.priority}`;
}

/** The auto error term of ``section[index]``, as the latest valid check derived it. */
function errorHint(spec: SpecDraft, section: RealtimeSection, index: number, ed: Editor): HTMLElement {
  const el = h("span", { class: "hint", title: "edit it in the rewards list (auto)" }, hintText(null));
  ed.onReport((report) => {
    const row = rewardRows(spec, report).find((r) => r.place.kind === "auto" && r.place.section === section
      && r.place.index === index);
    el.textContent = hintText(row?.term ?? null);
  });
  return el;
}

function removeItem(spec: SpecDraft, section: RealtimeSection, index: number): void {
  const items = spec[section] ?? [];
  items.splice(index, 1);
  if (!items.length) delete spec[section];
}

function scalarRow(spec: SpecDraft, i: number, ed: Editor): HTMLElement {
  const it = spec.realtime_info![i];
  const p = `realtime_info[${i}]`;
  return h("div", { class: "item-row", "data-testid": `rt-row-${i}` },
    ed.kit.labelSelect(`${p}.label`, "scalar", it.label, (v) => { it.label = v; }),
    ...ed.kit.labelledNum("min", `${p}.min`, () => it.min, (v) => { it.min = v ?? null; }, false),
    ...ed.kit.labelledNum("max", `${p}.max`, () => it.max, (v) => { it.max = v ?? null; }, false),
    ...generationFields(p, it, ed),
    errorHint(spec, "realtime_info", i, ed),
    ed.kit.removeButton(`rt-remove-${i}`, () => removeItem(spec, "realtime_info", i)));
}

/** The label a new item starts with: ``preferred`` when the registry has it. */
function firstLabel(names: string[], preferred: string): string {
  return names.includes(preferred) ? preferred : names[0];
}

export function renderRealtimeInfo(spec: SpecDraft, ed: Editor): HTMLElement {
  const rows = (spec.realtime_info ?? []).map((_, i) => scalarRow(spec, i, ed));
  const add = ed.kit.addButton("rt-add", "+ real-time scalar", () => {
    (spec.realtime_info ??= []).push(newRealtimeInfo(firstLabel(ed.kit.labelsOf("scalar"), "CoMVelX")));
  });
  return ed.kit.section("Real-time scalars (realtime_info)", "realtime_info", ...rows, add);
}

function vectorFields(p: string, item: Draft<RealtimePosition>, key: "min" | "max", ed: Editor): HTMLElement {
  return h("span", { class: "vec" }, h("label", { class: "lbl" }, key),
    ...[0, 1, 2].map((k) => ed.kit.num(`${p}.${key}[${k}]`, () => item[key]?.[k], (v) => {
      if (!Array.isArray(item[key])) item[key] = [0, 0, 0];
      item[key][k] = v ?? null;
    }, false, { placeholder: "xyz"[k] })));
}

function positionRow(spec: SpecDraft, i: number, ed: Editor): HTMLElement {
  const it = spec.realtime_positions![i];
  const p = `realtime_positions[${i}]`;
  const horizontal = ed.kit.checkbox(!!it.horizontal_only, (on) => setKey(it, "horizontal_only", on ? true : undefined));
  return h("div", { class: "item-row", "data-testid": `rp-row-${i}` },
    ed.kit.labelSelect(`${p}.label`, "position", it.label, (v) => { it.label = v; }),
    vectorFields(p, it, "min", ed), vectorFields(p, it, "max", ed),
    ...generationFields(p, it, ed),
    h("label", { class: "check" }, ed.kit.field(`${p}.horizontal_only`, horizontal), "horizontal only"),
    errorHint(spec, "realtime_positions", i, ed),
    ed.kit.removeButton(`rp-remove-${i}`, () => removeItem(spec, "realtime_positions", i)));
}

export function renderRealtimePositions(spec: SpecDraft, ed: Editor): HTMLElement {
  const rows = (spec.realtime_positions ?? []).map((_, i) => positionRow(spec, i, ed));
  const add = ed.kit.addButton("rp-add", "+ real-time position", () => {
    (spec.realtime_positions ??= []).push(newRealtimePosition(firstLabel(ed.kit.labelsOf("position"), "LeftHand")));
  });
  return ed.kit.section("Real-time positions (realtime_positions)", "realtime_positions", ...rows, add);
}
