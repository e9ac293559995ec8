// The editor's inputs: each carries the spec path the server names in its errors
// (data-path) and an error slot beside it; every change calls the editor's `edited`.
import type { Label } from "../../apitypes";
import { h, select } from "../../dom";
import { parseNumber } from "../../specmodel";

/** What a number input writes: a number, the text typed, null (empty), or undefined
 * (empty in an optional field: the key is removed, its default applies). */
export type Entered = number | string | null | undefined;

/** A mapping the editor writes into (a section of the draft spec). */
export type Writable = Record<string, unknown>;

/** Set obj[key], or remove the key for undefined. */
export function setKey(obj: object, key: string, v: unknown): void {
  if (v === undefined) delete (obj as Writable)[key];
  else (obj as Writable)[key] = v;
}

/** An error slot of the server's path ``path`` (hidden while there is no error). */
export function errorSlot(path: string): HTMLElement {
  const err = h("span", { class: "field-error", "data-path": path, "data-testid": `error-${path}` });
  err.hidden = true;
  return err;
}

export interface ChoiceOptions {
  structural?: boolean; // the form re-renders after a change
  label?: string;
  attrs?: Record<string, string>;
}

export class FormKit {
  constructor(private onEdit: (structural: boolean) => void, private labels: () => Label[]) {}

  edited(structural = false): void {
    this.onEdit(structural);
  }

  /** Wrap an input with its error slot (data-path = the spec path the server reports). */
  field(path: string, input: HTMLElement, label?: string): HTMLElement {
    input.dataset.path = path;
    input.classList.add("input");
    return h("span", { class: "field" }, label ? h("label", { class: "lbl" }, label) : null, input, errorSlot(path));
  }

  /** A number input showing get() and writing set(); `optional`: empty removes the key. */
  num(path: string, get: () => unknown, set: (v: Entered) => void, optional: boolean,
    attrs: Record<string, string> = {}): HTMLElement {
    const v = get();
    const inp = h("input", { type: "number", step: "any", value: v === null || v === undefined ? "" : String(v), class: "num", ...attrs });
    inp.addEventListener("input", () => {
      const parsed = parseNumber(inp.value);
      set(parsed === null && optional ? undefined : parsed);
      this.edited();
    });
    return this.field(path, inp);
  }

  /** A labelled number input (``lbl`` then the input). */
  labelledNum(label: string, path: string, get: () => unknown, set: (v: Entered) => void,
    optional: boolean, attrs: Record<string, string> = {}): HTMLElement[] {
    return [h("label", { class: "lbl" }, label), this.num(path, get, set, optional, attrs)];
  }

  /** A select of ``options`` writing onChange(value); `structural`: the form re-renders. */
  choice(path: string, options: readonly (string | [string, string])[], value: string,
    onChange: (v: string) => void, how: ChoiceOptions = {}): HTMLElement {
    const s = select([...options], value, how.attrs ?? {});
    s.addEventListener("change", () => {
      onChange(s.value);
      this.edited(how.structural ?? false);
    });
    return this.field(path, s, how.label);
  }

  /** A select of the registry's labels of one kind (the current value kept if unknown). */
  labelSelect(path: string, kind: Label["kind"], value: string, onChange: (v: string) => void): HTMLElement {
    const names = this.labelsOf(kind);
    return this.choice(path, names.includes(value) || !value ? names : [value, ...names], value, onChange,
      { structural: true });
  }

  labelsOf(kind: Label["kind"]): string[] {
    return this.labels().filter((l) => l.kind === kind).map((l) => l.name);
  }

  /** A checkbox writing onChange(checked). */
  checkbox(checked: boolean, onChange: (checked: boolean) => void, attrs: Record<string, string> = {},
    structural = false): HTMLInputElement {
    const b = h("input", { type: "checkbox", checked, ...attrs });
    b.addEventListener("change", () => {
      onChange(b.checked);
      this.edited(structural);
    });
    return b;
  }

  section(title: string, path: string, ...body: (Node | null)[]): HTMLElement {
    return h("fieldset", { class: "section", "data-section": path }, h("legend", {}, title), errorSlot(path), ...body);
  }

  removeButton(testid: string, onclick: () => void): HTMLElement {
    return h("button", { class: "remove", title: "remove", "data-testid": testid, onclick: () => { onclick(); this.edited(true); } }, "✕");
  }

  addButton(testid: string, text: string, onclick: () => void): HTMLElement {
    return h("button", { "data-testid": testid, onclick: () => { onclick(); this.edited(true); } }, text);
  }
}
