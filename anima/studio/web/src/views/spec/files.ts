// The editor's toolbar: open a workspace spec, start one from a preset or from
// nothing, save it (PUT /api/specs/PATH: the editor then holds what the server wrote),
// and go train it.
import { ApiError, encPath } from "../../api";
import type { Ctx } from "../../ctx";
import { h } from "../../dom";
import { type SpecDraft, cleanSpec, rebaseCharacter } from "../../specmodel";
import type { SpecEditor } from "./view";

interface SpecFile { path: string; yaml: string; spec?: SpecDraft; invalid?: { error: string } }

/** The first of ``NAME.yaml``, ``NAME-2.yaml``, ... not in ``taken``. */
export function freeSpecPath(name: string, taken: string[]): string {
  let path = `${name}.yaml`;
  for (let k = 2; taken.includes(path); k++) path = `${name}-${k}.yaml`;
  return path;
}

export class Toolbar {
  readonly specSelect = h("select", { "data-testid": "spec-open-select" });
  readonly presetSelect = h("select", { "data-testid": "spec-preset-select" });
  readonly pathInput = h("input", { type: "text", placeholder: "my-spec.yaml", "data-testid": "spec-path", size: 28 });
  readonly saveStatus = h("div", { class: "save-status", "data-testid": "spec-save-status" });
  readonly yamlBox = h("pre", { class: "yaml", "data-testid": "spec-yaml" });
  private specFiles: string[] = [];

  constructor(private ctx: Ctx, private editor: SpecEditor) {
    this.pathInput.addEventListener("input", () => this.moved(this.pathInput.value.trim()));
  }

  /** The spec is to be saved at ``path`` now: its character keeps naming the same file. */
  private moved(path: string): void {
    const from = this.ctx.store.path;
    this.ctx.store.path = path;
    if (rebaseCharacter(this.ctx.store.spec, from, path)) this.ctx.store.update(() => {}, "path");
    this.editor.validateSoon();
  }

  /** The toolbar's row of controls. */
  element(): HTMLElement {
    const button = (testid: string, text: string, onclick: () => void, cls = "") =>
      h("button", { "data-testid": testid, class: cls || null, onclick }, text);
    return h("div", { class: "toolbar" },
      h("span", { class: "group" }, this.specSelect, button("spec-open", "Open", () => void this.open())),
      h("span", { class: "group" }, this.presetSelect,
        button("spec-from-preset", "New from preset", () => void this.fromPreset()),
        button("spec-new", "New empty", () => void this.startEmpty())),
      h("span", { class: "group" }, h("label", {}, "specs/ ", this.pathInput),
        button("spec-save", "Save", () => void this.save(), "primary"),
        h("button", { "data-testid": "spec-train", title: "train the saved spec", onclick: () => this.ctx.showTab("training") },
          "Train…")));
  }

  /** Edit ``spec`` at ``path``; ``yaml``: what the server holds for it. */
  async edit(spec: SpecDraft, path: string, yaml = "", source = "load"): Promise<void> {
    this.pathInput.value = path;
    this.yamlBox.textContent = yaml;
    await this.editor.load(spec, path, source);
  }

  setPresets(names: string[]): void {
    this.presetSelect.innerHTML = "";
    for (const n of names) this.presetSelect.append(h("option", { value: n }, n));
    if (names.includes("velocity-run")) this.presetSelect.value = "velocity-run";
  }

  /** List the workspace's specs again (the chosen one stays chosen). */
  async refreshSpecs(): Promise<void> {
    const keep = this.specSelect.value;
    this.specFiles = (await this.ctx.api.get<{ path: string }[]>("/api/specs")).map((f) => f.path);
    this.specSelect.innerHTML = "";
    this.specSelect.append(h("option", { value: "" }, this.specFiles.length ? "— open a spec —" : "(no specs yet)"));
    for (const f of this.specFiles) this.specSelect.append(h("option", { value: f }, f));
    if (this.specFiles.includes(keep)) this.specSelect.value = keep;
  }

  private async open(): Promise<void> {
    const p = this.specSelect.value;
    if (!p) return;
    try {
      const out = await this.ctx.api.get<SpecFile>(`/api/specs/${encPath(p)}`);
      if (out.invalid || !out.spec) {
        this.saveStatus.textContent = `specs/${p} no longer validates (${out.invalid?.error}); its YAML is below`;
        this.yamlBox.textContent = out.yaml;
        return;
      }
      await this.edit(out.spec, out.path, out.yaml);
      this.saveStatus.textContent = `opened specs/${out.path}`;
    } catch (err) {
      this.saveStatus.textContent = (err as Error).message;
    }
  }

  private async fromPreset(): Promise<void> {
    const name = this.presetSelect.value;
    if (!name) return;
    const out = await this.ctx.api.get<{ spec: SpecDraft }>(`/api/presets/${encodeURIComponent(name)}`);
    await this.edit(out.spec, freeSpecPath(name, this.specFiles));
    this.saveStatus.textContent = `new spec from preset ${name} (not saved yet)`;
  }

  private async startEmpty(): Promise<void> {
    await this.edit({ character: "walker" }, "new-spec.yaml");
    this.saveStatus.textContent = "new empty spec (not saved yet)";
  }

  private async save(): Promise<void> {
    const path = this.pathInput.value.trim();
    if (!path) {
      this.saveStatus.textContent = "give the spec a path (e.g. my-spec.yaml)";
      return;
    }
    this.editor.validateSoon.flush?.();
    try {
      const out = await this.ctx.api.put<SpecFile & { spec: SpecDraft }>(`/api/specs/${encPath(path)}`,
        cleanSpec(this.ctx.store.spec));
      await this.edit(out.spec, out.path, out.yaml, "saved");
      this.saveStatus.textContent = `saved specs/${out.path}`;
      this.saveStatus.dataset.saved = out.path;
      await this.refreshSpecs();
    } catch (err) {
      if (err instanceof ApiError && err.status === 422) {
        this.editor.showInvalid(err);
        this.saveStatus.textContent = `not saved: ${err.error}`;
      } else {
        this.saveStatus.textContent = `not saved: ${(err as Error).message}`;
      }
    }
  }
}
