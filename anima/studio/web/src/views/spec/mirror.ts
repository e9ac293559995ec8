// Mirror symmetry (spec `mirror`), under the limb pairs' S / A boxes: off, or on with
// its two ways — each minibatch's mirror image added to it (augment) and a loss on the
// policy mean weighted by `loss`. Every output stays free (unlike S / A).
import { h } from "../../dom";
import { DEFAULTS } from "../../spec.generated";
import type { SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { type Writable, errorSlot, setKey } from "./form";

function mirrorOf(spec: SpecDraft): Writable | undefined {
  const m = (spec as Writable).mirror;
  return m && typeof m === "object" ? (m as Writable) : undefined;
}

/** The mirror's rows: a toggle, then augment and the loss weight when on. */
export function renderMirror(spec: SpecDraft, ed: Editor): HTMLElement {
  const mirror = mirrorOf(spec);
  const toggle = ed.kit.checkbox(!!mirror, (checked) => {
    if (checked) (spec as Writable).mirror = {};
    else delete (spec as Writable).mirror;
  }, { "data-testid": "mirror-on" }, true);
  const rows: HTMLElement[] = [h("div", { class: "row wrap" }, h("label", { class: "check" }, toggle,
    "mirror: the mirror of a state gets the mirror of the action (every output free)"))];
  if (mirror) {
    const augment = ed.kit.checkbox(mirror.augment === undefined ? DEFAULTS.Mirror.augment : !!mirror.augment,
      (checked) => setKey(mirror, "augment", checked === DEFAULTS.Mirror.augment ? undefined : checked),
      { "data-testid": "mirror-augment" });
    rows.push(h("div", { class: "row wrap" },
      h("label", { class: "check" }, ed.kit.field("mirror.augment", augment), "add each minibatch's mirror image"),
      ...ed.kit.labelledNum("loss weight", "mirror.loss", () => mirror.loss, (v) => setKey(mirror, "loss", v), true,
        { placeholder: String(DEFAULTS.Mirror.loss), "data-testid": "mirror-loss" })));
  }
  return h("div", { class: "mirror", "data-section": "mirror" }, errorSlot("mirror"), ...rows);
}
