// Mirror symmetry (spec `mirror`), under the limb pairs' S / A boxes: off, or on with
// its two ways — each minibatch's mirror image added to it (augment) and a loss on the
// policy mean weighted by `loss`. Every output stays free (unlike S / A). `mirror: true`
// (how the server writes the defaults) is on with the defaults.
import { h } from "../../dom";
import { DEFAULTS } from "../../spec.generated";
import type { SpecDraft } from "../../specmodel";
import type { Editor } from "./editor";
import { type Writable, errorSlot, setKey } from "./form";

/** The section's settings as they stand ({} for `true`), without touching the draft. */
function settingsOf(spec: SpecDraft): Writable {
  const m = (spec as Writable).mirror;
  return m && typeof m === "object" ? (m as Writable) : {};
}

/** Set one setting, turning a `true` into the mapping it stands for first. */
function setSetting(spec: SpecDraft, key: string, v: unknown): void {
  const draft = spec as Writable;
  if (!draft.mirror || typeof draft.mirror !== "object") draft.mirror = {};
  setKey(draft.mirror as Writable, key, v);
}

/** The mirror's rows: a toggle, then augment and the loss weight when on. */
export function renderMirror(spec: SpecDraft, ed: Editor): HTMLElement {
  const on = !!(spec as Writable).mirror;
  const settings = settingsOf(spec);
  const toggle = ed.kit.checkbox(on, (checked) => {
    if (checked) (spec as Writable).mirror = true;
    else delete (spec as Writable).mirror;
  }, { "data-testid": "mirror-on" }, true);
  const rows: HTMLElement[] = [h("div", { class: "row wrap" }, h("label", { class: "check" }, toggle,
    "mirror: the mirror of a state gets the mirror of the action (every output free)"))];
  if (on) {
    const augment = ed.kit.checkbox(settings.augment === undefined ? DEFAULTS.Mirror.augment : !!settings.augment,
      (checked) => setSetting(spec, "augment", checked === DEFAULTS.Mirror.augment ? undefined : checked),
      { "data-testid": "mirror-augment" });
    rows.push(h("div", { class: "row wrap" },
      h("label", { class: "check" }, ed.kit.field("mirror.augment", augment), "add each minibatch's mirror image"),
      ...ed.kit.labelledNum("loss weight", "mirror.loss", () => settings.loss, (v) => setSetting(spec, "loss", v), true,
        { placeholder: String(DEFAULTS.Mirror.loss), "data-testid": "mirror-loss" })));
  }
  return h("div", { class: "mirror", "data-section": "mirror" }, errorSlot("mirror"), ...rows);
}
