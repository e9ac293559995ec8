// The editor's status line: "valid: ..." with the report's sizes and warnings, or the error.
import type { CheckReport } from "../../apitypes";

export function validText(report: CheckReport): string {
  const terms = report.rewards.length;
  const warnings = report.warnings.length ? ` — warnings: ${report.warnings.join("; ")}` : "";
  return `valid: ${terms} reward term${terms === 1 ? "" : "s"}, observation ${report.obs_dim}, ` +
    `actions ${report.action_dim}${warnings}`;
}

export class StatusLine {
  constructor(readonly el: HTMLElement) {}

  say(text: string, ok: boolean): void {
    this.el.textContent = text;
    this.el.classList.toggle("ok", ok);
    this.el.classList.toggle("bad", !ok);
  }

  /** data-valid: "1" valid, "0" not, "pending" while an edit waits for its check */
  set valid(state: "1" | "0" | "pending") {
    this.el.dataset.valid = state;
  }
}
