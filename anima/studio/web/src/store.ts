// The spec being edited, in its YAML form (what anima.spec.to_dict returns and
// what /api/check and PUT /api/specs take), shared by the views.
import type { SpecDraft } from "./specmodel";

type Listener = (spec: SpecDraft, source: string) => void;

export class SpecStore {
  spec: SpecDraft = { character: "walker", rewards: [] };
  path = "";
  private listeners: Listener[] = [];

  onChange(fn: Listener): () => void {
    this.listeners.push(fn);
    return () => {
      this.listeners = this.listeners.filter((l) => l !== fn);
    };
  }

  /** Replace the whole spec (a load); ``source`` says who did it. */
  set(spec: SpecDraft, source = "load"): void {
    this.spec = spec;
    for (const l of this.listeners) l(this.spec, source);
  }

  /** Change the spec in place and tell everyone. */
  update(fn: (spec: SpecDraft) => void, source = "edit"): void {
    fn(this.spec);
    for (const l of this.listeners) l(this.spec, source);
  }
}
