// The server's error shown at its field: the slot of the path it names, or of the
// nearest enclosing field that has one.
import type { ApiError } from "../../api";
import { fieldForError } from "../../specmodel";

export function clearErrors(form: HTMLElement): void {
  for (const e of form.querySelectorAll<HTMLElement>(".field-error")) {
    e.textContent = "";
    e.hidden = true;
  }
  for (const i of form.querySelectorAll(".invalid")) i.classList.remove("invalid");
}

/** Show ``err`` (a 422 with the field's path and the rule) under its field: the rule at
 * the field itself, the whole message at an enclosing one. */
export function showErrorAtField(form: HTMLElement, err: ApiError): void {
  clearErrors(form);
  const path = err.path ?? "";
  const fields = [...form.querySelectorAll<HTMLElement>("[data-path]")].map((e) => e.dataset.path!);
  const at = path ? fieldForError(path, fields) : null;
  if (at === null) return;
  const slot = form.querySelector<HTMLElement>(`.field-error[data-path="${CSS.escape(at)}"]`);
  if (slot) {
    slot.textContent = at === path ? (err.rule ?? err.error) : err.error;
    slot.hidden = false;
  }
  form.querySelector<HTMLElement>(`.input[data-path="${CSS.escape(at)}"]`)?.classList.add("invalid");
}
