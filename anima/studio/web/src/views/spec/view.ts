// The spec form: renders the sections over the shared spec state, checks each edit
// with the server (POST /api/check) and shows the answer: the report's derived terms,
// or the error at the field whose path the server names.
import { ApiError } from "../../api";
import type { CharacterDesc, CheckReport } from "../../apitypes";
import type { Ctx, TabName } from "../../ctx";
import { debounce, h } from "../../dom";
import { type SpecDraft, characterName, cleanSpec, clone } from "../../specmodel";
import { renderBodies, renderSymmetry } from "./bodies";
import type { Editor, Reference } from "./editor";
import { clearErrors, showErrorAtField } from "./errors";
import { FormKit } from "./form";
import { renderGeneral } from "./general";
import { renderRealtimeInfo, renderRealtimePositions } from "./realtime";
import { renderRewards } from "./rewards";
import { renderPerturbations } from "./perturbations";
import { renderPhysics, renderTermination, renderTraining } from "./settings";
import { StatusLine, validText } from "./status";

const CHECK_DELAY_MS = 200;
const SAVEABLE_PATH = /^[A-Za-z0-9_.\-]+(\/[A-Za-z0-9_.\-]+)*\.ya?ml$/;

export class SpecEditor implements Editor {
  readonly form = h("div", { class: "spec-form" });
  readonly kit: FormKit;
  ref: Reference = { labels: [], characters: ["walker"], scenes: { flat: {} }, character: null, savedPoses: {} };
  private report: CheckReport | null = null; // the latest valid check's
  private lastError: ApiError | null = null; // the latest 422, shown again after a render
  private reportListeners: ((report: CheckReport) => void)[] = [];
  private checkSeq = 0;
  readonly validateSoon = debounce(() => void this.validate(), CHECK_DELAY_MS);

  constructor(private ctx: Ctx, readonly status: StatusLine) {
    this.kit = new FormKit((structural) => this.edited(structural), () => this.ref.labels);
  }

  get spec(): SpecDraft {
    return this.ctx.store.spec;
  }

  specPath(): string {
    return this.ctx.store.path;
  }

  showTab(name: TabName): void {
    this.ctx.showTab(name);
  }

  onReport(show: (report: CheckReport) => void): void {
    this.reportListeners.push(show);
    if (this.report) show(this.report);
  }

  render(): void {
    const spec = this.spec;
    this.form.innerHTML = "";
    this.reportListeners = [];
    this.form.append(
      renderGeneral(spec, this), renderRealtimeInfo(spec, this), renderRealtimePositions(spec, this),
      renderRewards(spec, this),
      h("div", { class: "two-col" }, renderSymmetry(spec, this), renderBodies(spec, this)),
      h("div", { class: "two-col" }, renderPhysics(spec, this), renderTermination(spec, this)),
      renderPerturbations(spec, this), renderTraining(spec, this));
    if (this.lastError) showErrorAtField(this.form, this.lastError);
  }

  /** After an edit: re-render when the structure changed, tell the other views, check soon. */
  edited(structural = false): void {
    this.status.valid = "pending";
    if (structural) this.render();
    this.ctx.store.update(() => {}, "spec");
    this.validateSoon();
  }

  /** Edit ``spec`` (saved at ``path``, or to be saved there): a fresh copy, checked. */
  async load(spec: SpecDraft, path: string, source = "load"): Promise<void> {
    this.lastError = null;
    this.ctx.store.path = path;
    this.status.valid = "pending";
    this.ctx.store.set(clone(spec), source);
    await this.loadCharacter();
    this.render();
    void this.validate();
  }

  async loadCharacter(): Promise<void> {
    const name = encodeURIComponent(characterName(this.spec, this.specPath()));
    try {
      this.ref.character = await this.ctx.api.get<CharacterDesc>(`/api/character?name=${name}`);
      const poses = await this.ctx.api.get<{ saved: Record<string, Record<string, number>> }>(`/api/poses?character=${name}`);
      this.ref.savedPoses = poses.saved;
    } catch {
      this.ref.character = null;
    }
  }

  /** Show a 422 from the server (a check or a save) at its field. */
  showInvalid(err: ApiError): void {
    this.lastError = err;
    showErrorAtField(this.form, err);
    this.status.say(err.error, false);
  }

  private showReport(report: CheckReport): void {
    this.report = report;
    this.lastError = null;
    clearErrors(this.form);
    this.status.say(validText(report), true);
    this.status.valid = "1";
    for (const show of this.reportListeners) show(report);
  }

  async validate(): Promise<void> {
    const seq = ++this.checkSeq;
    // relative files (a poses library) resolve from the folder the spec is saved in
    const path = this.specPath();
    const at = SAVEABLE_PATH.test(path) ? `?path=${encodeURIComponent(path)}` : "";
    try {
      const report = await this.ctx.api.post<CheckReport>(`/api/check${at}`, cleanSpec(this.spec));
      if (seq === this.checkSeq) this.showReport(report);
    } catch (err) {
      if (seq !== this.checkSeq) return;
      this.status.valid = "0";
      if (err instanceof ApiError && err.status === 422) this.showInvalid(err);
      else this.status.say((err as Error).message, false);
    }
  }
}
