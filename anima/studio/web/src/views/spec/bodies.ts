// The character's structure: symmetry per limb pair (S / A, exclusive) and mirror
// symmetry, and per body
// its locks (R / T) and whether it may touch the ground.
import { h } from "../../dom";
import { type SpecDraft, contactsOf, locksOf, setContact, setLock, setSymmetry, symmetryOf } from "../../specmodel";
import type { Editor } from "./editor";
import { errorSlot } from "./form";
import { renderLockFade } from "./lockfade";
import { renderMirror } from "./mirror";

const MODES = ["S", "A"] as const;
const LOCK_KINDS = ["rotation", "translation"] as const;

function symmetryRow(spec: SpecDraft, pair: string, lr: { left: string; right: string }, ed: Editor): HTMLElement {
  const mode = symmetryOf(spec, pair);
  const boxes = MODES.map((m) => ed.kit.checkbox(mode === m, (checked) => {
    setSymmetry(spec, pair, m, checked);
    const now = symmetryOf(spec, pair);
    boxes.forEach((b, k) => { b.checked = MODES[k] === now; });
  }, { "data-testid": `sym-${pair}-${m}` }));
  return h("tr", {}, h("td", {}, pair), h("td", { class: "hint" }, `${lr.left} / ${lr.right}`),
    h("td", {}, ed.kit.field(`symmetry.${pair}`, boxes[0])), h("td", {}, boxes[1]));
}

export function renderSymmetry(spec: SpecDraft, ed: Editor): HTMLElement {
  const table = h("table", { class: "grid" },
    h("tr", {}, h("th", {}, "limb pair"), h("th", {}, "left / right"), h("th", {}, "S"), h("th", {}, "A")));
  for (const [pair, lr] of Object.entries(ed.ref.character?.limb_pairs ?? {})) table.append(symmetryRow(spec, pair, lr, ed));
  return ed.kit.section("Symmetry (S: same, A: antisymmetric)", "symmetry", table, renderMirror(spec, ed));
}

function bodyRow(spec: SpecDraft, body: string, groundOk: string[], ed: Editor): HTMLElement {
  const locked = locksOf(spec, body);
  const locks = LOCK_KINDS.map((k) => ed.kit.checkbox(locked.has(k), (checked) => setLock(spec, body, k, checked),
    { "data-testid": `lock-${body}-${k[0].toUpperCase()}` }));
  const ground = ed.kit.checkbox(contactsOf(spec, groundOk).has(body),
    (checked) => setContact(spec, body, checked, groundOk), { "data-testid": `contact-${body}` });
  return h("tr", {}, h("td", {}, body), h("td", {}, ed.kit.field(`locks.${body}`, locks[0])), h("td", {}, locks[1]),
    h("td", {}, ground));
}

export function renderBodies(spec: SpecDraft, ed: Editor): HTMLElement {
  const groundOk = ed.ref.character?.ground_ok ?? [];
  const table = h("table", { class: "grid" },
    h("tr", {}, h("th", {}, "body"), h("th", { title: "rotation" }, "R"), h("th", { title: "translation" }, "T"),
      h("th", { title: "may touch the ground (termination.allowed_contacts)" }, "ground")));
  for (const body of ed.ref.character?.bodies ?? []) table.append(bodyRow(spec, body, groundOk, ed));
  return ed.kit.section("Bodies: locks (R: rotation, T: translation) and ground contact", "locks", table,
    errorSlot("termination.allowed_contacts"), renderLockFade(spec, ed));
}
