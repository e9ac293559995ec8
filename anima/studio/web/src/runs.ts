// Runs in the Training view: the name a new run gets by default, and how a run's
// state reads.
import type { RunInfo } from "./apitypes";

/** The name of what a source ("spec:sub/gallop.yaml" or "preset:gallop") trains:
 * the spec's file name without its folder and suffix, or the preset's name. */
export function sourceName(source: string): string {
  const value = source.slice(source.indexOf(":") + 1);
  return value.split("/").pop()!.replace(/\.ya?ml$/, "");
}

/** The first of ``base``, ``base-2``, ``base-3``, ... that no run has. */
export function freeRunName(base: string, taken: Iterable<string>): string {
  const names = new Set(taken);
  let name = base;
  for (let k = 2; names.has(name); k++) name = `${base}-${k}`;
  return name;
}

/** A trainer's exit code from a signal (128 + n, as `anima train` exits after SIGINT or
 * SIGTERM, or negative: killed) means it was stopped. */
function stoppedBySignal(code: number): boolean {
  return code < 0 || code >= 128;
}

/** The run's state as the runs table shows it: running; finished (trained to the end);
 * stopped (by a person, a signal, or by a server before this one); failed (exit N). */
export function runStatusText(run: Pick<RunInfo, "status" | "finished" | "returncode">): string {
  if (run.status === "running") return "running";
  if (run.finished) return "finished";
  if (run.returncode === null || stoppedBySignal(run.returncode)) return "stopped";
  return `failed (exit ${run.returncode})`;
}
