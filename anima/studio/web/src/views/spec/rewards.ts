// The rewards list: the manual rewards, then the auto error term of each real-time
// item, marked auto. Each row's term (its name, and an auto term's values with the
// defaults filled in) is the server's: the latest valid check report's.
import type { ReportTerm } from "../../apitypes";
import { h } from "../../dom";
import { CHOICES } from "../../spec.generated";
import { type RewardRow, type SpecDraft, newReward, rewardRows, setErrorReward } from "../../specmodel";
import type { Editor } from "./editor";

const TERM_VALUES = ["tol_min", "tol_max", "priority"] as const;
const NEW_REWARD_LABEL = "HeadHeightRelFeet";

/** Name the row after its term (data-testid "reward-row-<name>"; its path while unknown). */
function nameRow(el: HTMLElement, row: RewardRow, term: ReportTerm | null): void {
  el.dataset.testid = `reward-row-${term?.name ?? row.path}`;
  el.dataset.term = term?.name ?? "";
}

/** Follow the reports: each calls ``show`` with the term of the row now at ``place``. */
function followTerm(spec: SpecDraft, row: RewardRow, ed: Editor, show: (term: ReportTerm | null) => void): void {
  const same = (r: RewardRow) => r.path === row.path;
  ed.onReport((report) => show(rewardRows(spec, report).find(same)?.term ?? null));
}

function manualRow(spec: SpecDraft, row: RewardRow, index: number, ed: Editor): HTMLElement {
  const it = spec.rewards![index];
  const p = row.path;
  const el = h("div", { class: "item-row reward" },
    ed.kit.labelSelect(`${p}.label`, "scalar", it.label, (v) => { it.label = v; }),
    ed.kit.choice(`${p}.objective`, CHOICES.Reward.objective, it.objective ?? "maximize", (v) => { it.objective = v; }),
    ...TERM_VALUES.flatMap((key) =>
      ed.kit.labelledNum(key, `${p}.${key}`, () => it[key], (v) => { it[key] = v ?? null; }, false)),
    ed.kit.removeButton(`reward-remove-${index}`, () => {
      spec.rewards!.splice(index, 1);
      if (!spec.rewards!.length) delete spec.rewards;
    }));
  nameRow(el, row, row.term);
  followTerm(spec, row, ed, (term) => nameRow(el, row, term));
  return el;
}

function autoRow(spec: SpecDraft, row: RewardRow, ed: Editor): HTMLElement {
  if (row.place.kind !== "auto") throw new Error("an auto row needs a real-time item");
  const { section, index } = row.place;
  const item = spec[section]![index];
  const name = h("span", { class: "term-name" });
  const objective = h("span", { class: "objective" });
  const inputs = TERM_VALUES.map((key) => ed.kit.num(`${row.path}.${key}`, () => item.error_reward?.[key],
    (v) => setErrorReward(spec, section, index, key, v ?? null), true));
  const el = h("div", { class: "item-row reward auto", "data-auto": "1" },
    name, h("span", { class: "badge" }, "auto"), objective,
    ...TERM_VALUES.flatMap((key, k) => [h("label", { class: "lbl" }, key), inputs[k]]),
    h("span", { class: "hint" }, `from ${section}[${index}]`));
  const show = (term: ReportTerm | null) => {
    nameRow(el, row, term);
    name.textContent = term?.name ?? "(its term is named once the spec checks valid)";
    objective.textContent = term ? `${term.objective} error` : "";
    TERM_VALUES.forEach((key, k) => {  // an empty input means the value the term has
      inputs[k].querySelector("input")!.placeholder = term ? String(term[key]) : "";
    });
  };
  show(row.term);
  followTerm(spec, row, ed, show);
  return el;
}

export function renderRewards(spec: SpecDraft, ed: Editor): HTMLElement {
  const rows = rewardRows(spec, null).map((row) =>
    row.place.kind === "manual" ? manualRow(spec, row, row.place.index, ed) : autoRow(spec, row, ed));
  const add = ed.kit.addButton("reward-add", "+ reward", () => {
    (spec.rewards ??= []).push(newReward(NEW_REWARD_LABEL));
  });
  return ed.kit.section("Conditional rewards", "rewards", ...rows, add);
}
