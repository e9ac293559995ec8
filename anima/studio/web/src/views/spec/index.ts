// The spec editor (the seed's Inspector): lists and checkboxes over the spec's YAML
// form, every edit validated by the server (POST /api/check), the error shown at the
// field whose path the server names. The sections live in their own modules
// (general, realtime, rewards, bodies, settings); view.ts holds the form and its
// checking, files.ts the toolbar.
import type { Label } from "../../apitypes";
import type { Ctx } from "../../ctx";
import { h } from "../../dom";
import { newReward } from "../../specmodel";
import { Toolbar } from "./files";
import { StatusLine } from "./status";
import { SpecEditor } from "./view";

const FIRST_SPEC = { character: "walker", rewards: [newReward("HeadHeightRelFeet")] };

/** Fetch the reference data (labels, characters, scenes, presets), then start editing
 * a small new spec. */
async function start(el: HTMLElement, ctx: Ctx, editor: SpecEditor, toolbar: Toolbar): Promise<void> {
  const [labels, characters, scenes, presets] = await Promise.all([
    ctx.api.get<Label[]>("/api/labels"), ctx.api.get<string[]>("/api/characters"),
    ctx.api.get<Record<string, Record<string, number>>>("/api/scenes"), ctx.api.get<{ name: string }[]>("/api/presets"),
  ]);
  Object.assign(editor.ref, { labels, characters, scenes });
  toolbar.setPresets(presets.map((p) => p.name));
  await toolbar.refreshSpecs();
  await toolbar.edit(FIRST_SPEC, "new-spec.yaml");
  el.dataset.ready = "1";
}

/** Keep up with the other views: the spec list when the tab opens, the pose editor's
 * change of the initial pose (and of the saved poses). */
function follow(ctx: Ctx, editor: SpecEditor, toolbar: Toolbar): void {
  window.addEventListener("anima-tab", (ev) => {
    if ((ev as CustomEvent).detail === "spec") void toolbar.refreshSpecs();
  });
  ctx.store.onChange((_spec, source) => {
    if (source !== "pose") return;
    void editor.loadCharacter().then(() => {
      editor.render();
      editor.validateSoon();
    });
  });
}

export function mount(el: HTMLElement, ctx: Ctx): void {
  const status = new StatusLine(h("div", { class: "status", "data-testid": "spec-status" }, "…"));
  const editor = new SpecEditor(ctx, status);
  const toolbar = new Toolbar(ctx, editor);
  el.append(toolbar.element(), status.el, toolbar.saveStatus, editor.form,
    h("details", { class: "yaml-box" }, h("summary", {}, "Saved YAML (what the server wrote)"), toolbar.yamlBox));
  follow(ctx, editor, toolbar);
  start(el, ctx, editor, toolbar).catch((err) =>
    status.say(`could not reach the studio server: ${(err as Error).message}`, false));
}
