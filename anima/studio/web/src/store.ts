// The spec being edited, in its YAML form (what anima.spec.to_dict returns and
// what /api/check and PUT /api/specs take), shared by the views.

export type SpecForm = Record<string, any>;

type Listener = (spec: SpecForm, source: string) => void;

export class SpecStore {
  spec: SpecForm = { character: "walker", rewards: [] };
  path = "";
  private listeners: Listener[] = [];

  onChange(fn: Listener): () => void {
    this.listeners.push(fn);
    return () => {
      this.listeners = this.listeners.filter((l) => l !== fn);
    };
  }

  /** Replace the whole spec (a load); ``source`` says who did it. */
  set(spec: SpecForm, source = "load"): void {
    this.spec = spec;
    for (const l of this.listeners) l(this.spec, source);
  }

  /** Change the spec in place and tell everyone. */
  update(fn: (spec: SpecForm) => void, source = "edit"): void {
    fn(this.spec);
    for (const l of this.listeners) l(this.spec, source);
  }
}
