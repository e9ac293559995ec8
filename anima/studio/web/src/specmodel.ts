// Pure functions over the spec's YAML form (the object anima.spec.to_dict returns):
// the rows of the rewards list paired with the server's check report, error paths ->
// fields, symmetry and locks toggles, the initial pose, and cleaning the state before
// it is sent.
import type { CheckReport, ReportTerm } from "./apitypes";
import type { RealtimeInfo, RealtimePosition, Reward, SpecForm, Termination } from "./spec.generated";

/** The editor's copy of a spec: the YAML form's shape, each value as the user left it
 * (a number field may hold the text typed, or null when empty; a choice any string)
 * until the server names it wrong. */
export type Draft<T> = T extends number ? number | string | null
  : T extends string ? string
    : T extends (infer U)[] ? Draft<U>[]
      : T extends object ? { [K in keyof T]: Draft<T[K]> }
        : T;
export type SpecDraft = Draft<SpecForm>;
export type RealtimeDraft = Draft<RealtimeInfo> | Draft<RealtimePosition>;

export const REALTIME_SECTIONS = ["realtime_info", "realtime_positions"] as const;
export type RealtimeSection = (typeof REALTIME_SECTIONS)[number];

/** Where a reward term comes from: a manual reward, or a real-time item's auto term. */
export type RewardPlace =
  | { kind: "manual"; index: number }
  | { kind: "auto"; section: RealtimeSection; index: number };

export interface RewardRow {
  place: RewardPlace;
  /** where its values live: "rewards[i]" or "realtime_info[i].error_reward" */
  path: string;
  /** the term the server derived (its name, and its values with the defaults filled in);
   * null while no check of the current spec covers it */
  term: ReportTerm | null;
}

/** The rows of the rewards list: each manual reward, then the auto error term of each
 * real-time item (realtime_info first), each paired with its term in ``report``. The
 * report lists the terms in that order; a term is paired only while its label is still
 * the one at that place (the spec may have changed since its last valid check). */
export function rewardRows(spec: SpecDraft, report: CheckReport | null): RewardRow[] {
  const terms = report?.rewards ?? [];
  const manual = terms.filter((t) => !t.auto);
  const auto = terms.filter((t) => t.auto);
  const offset = { realtime_info: 0, realtime_positions: report?.realtime_info.length ?? 0 };
  const same = (term: ReportTerm | undefined, label: unknown) => (term && term.label === label ? term : null);
  const rows: RewardRow[] = (spec.rewards ?? []).map((r, index) => ({
    place: { kind: "manual", index }, path: `rewards[${index}]`, term: same(manual[index], r?.label),
  }));
  for (const section of REALTIME_SECTIONS) {
    const items: RealtimeDraft[] = spec[section] ?? [];
    const known = report ? report[section].length : 0;
    items.forEach((it, index) => rows.push({
      place: { kind: "auto", section, index }, path: `${section}[${index}].error_reward`,
      term: index < known ? same(auto[offset[section] + index], it?.label) : null,
    }));
  }
  return rows;
}

/** Set one of an auto term's error_reward values (null: back to its default). */
export function setErrorReward(spec: SpecDraft, section: RealtimeSection, i: number,
  key: "tol_min" | "tol_max" | "priority", value: number | string | null): void {
  const item = spec[section]?.[i];
  if (!item) return;
  const e = { ...(item.error_reward ?? {}) };
  if (value === null) delete e[key];
  else e[key] = value;
  if (Object.keys(e).length) item.error_reward = e;
  else delete item.error_reward;
}

/** Split "rewards[1].tol_max" into ["rewards", 1, "tol_max"]. */
export function parsePath(path: string): (string | number)[] {
  const out: (string | number)[] = [];
  const re = /([^.[\]]+)|\[(\d+)\]/g;
  let m: RegExpExecArray | null;
  while ((m = re.exec(path))) out.push(m[2] !== undefined ? Number(m[2]) : m[1]);
  return out;
}

/** The inverse of parsePath (anima.spec._path). */
export function joinPath(parts: (string | number)[]): string {
  let out = "";
  for (const p of parts) out += typeof p === "number" ? `[${p}]` : out ? `.${p}` : p;
  return out;
}

/** The field an error's path belongs to: the path itself when a field has it, else the
 * nearest enclosing one ("locks.pelvis[0]" -> "locks.pelvis", "initial_pose.x" ->
 * "initial_pose"); null when none (show it at the top). */
export function fieldForError(path: string, fields: Iterable<string>): string | null {
  const known = new Set(fields);
  const parts = parsePath(path);
  while (parts.length) {
    const p = joinPath(parts);
    if (known.has(p)) return p;
    parts.pop();
  }
  return null;
}

/** Symmetry checkboxes: S and A of one limb pair are exclusive (one value per pair). */
export function setSymmetry(spec: SpecDraft, pair: string, mode: "S" | "A", checked: boolean): void {
  const sym: Record<string, string | null> = { ...(spec.symmetry ?? {}) };
  if (checked) sym[pair] = mode;
  else if ((sym[pair] ?? "none").toUpperCase() === mode) delete sym[pair];
  for (const k of Object.keys(sym)) if (sym[k] === "none" || sym[k] == null) delete sym[k];
  if (Object.keys(sym).length) spec.symmetry = sym as Record<string, string>;
  else delete spec.symmetry;
}

export function symmetryOf(spec: SpecDraft, pair: string): "S" | "A" | "none" {
  const v = spec.symmetry?.[pair];
  if (typeof v === "string" && (v.toUpperCase() === "S" || v.toUpperCase() === "A")) return v.toUpperCase() as "S" | "A";
  return "none";
}

const LOCK_WORDS: Record<string, "rotation" | "translation"> = {
  r: "rotation", rotation: "rotation", t: "translation", translation: "translation",
};

export function locksOf(spec: SpecDraft, body: string): Set<"rotation" | "translation"> {
  const v = spec.locks?.[body];
  const list = typeof v === "string" ? [v] : Array.isArray(v) ? v : [];
  const out = new Set<"rotation" | "translation">();
  for (const k of list) if (typeof k === "string" && LOCK_WORDS[k.toLowerCase()]) out.add(LOCK_WORDS[k.toLowerCase()]);
  return out;
}

/** Locks checkboxes: R (rotation) and T (translation) per body, canonical order. */
export function setLock(spec: SpecDraft, body: string, kind: "rotation" | "translation", checked: boolean): void {
  const now = locksOf(spec, body);
  if (checked) now.add(kind);
  else now.delete(kind);
  const locks: Record<string, string[]> = { ...(spec.locks ?? {}) };
  const list = (["rotation", "translation"] as const).filter((k) => now.has(k));
  if (list.length) locks[body] = list;
  else delete locks[body];
  if (Object.keys(locks).length) spec.locks = locks;
  else delete spec.locks;
}

export type PoseChoice =
  | { kind: "builtin"; name: string }
  | { kind: "saved"; name: string; pose: Record<string, number> }
  | { kind: "inline"; pose: Record<string, number> };

/** The poses library's path as a spec at specs/<specPath> refers to it. */
export function libraryRef(specPath: string): string {
  const depth = specPath ? specPath.split("/").length - 1 : 0;
  return `${"../".repeat(depth + 1)}poses/_library.yaml`;
}

/** Make the spec start from a pose: a built-in pose by name; a saved pose by name with
 * `poses:` naming the workspace's pose library (or, when the spec holds its own poses
 * mapping, copied into it); an unsaved pose as inline angles. */
export function applyInitialPose(spec: SpecDraft, choice: PoseChoice, specPath = ""): void {
  if (choice.kind === "builtin") {
    if (choice.name === "stand") delete spec.initial_pose;
    else spec.initial_pose = choice.name;
    return;
  }
  if (choice.kind === "inline") {
    spec.initial_pose = { ...choice.pose };
    return;
  }
  const lib = libraryRef(specPath);
  if (spec.poses && typeof spec.poses === "object") {
    spec.poses = { ...spec.poses, [choice.name]: { ...choice.pose } };
  } else if (typeof spec.poses === "string" && spec.poses !== lib) {
    spec.initial_pose = { ...choice.pose }; // another file: keep it, start from the angles
    return;
  } else {
    spec.poses = lib;
  }
  spec.initial_pose = choice.name;
}

/** Whether a spec's ``character:`` names a descriptor file (else a bundled character). */
export function isDescriptorRef(ref: string): boolean {
  return /\.ya?ml$/.test(ref);
}

/** ``parts`` with each "." dropped and each ".." taking back the part before it; null
 * when a ".." climbs above the first part. */
function normalized(parts: string[]): string[] | null {
  const out: string[] = [];
  for (const p of parts) {
    if (p === "" || p === ".") continue;
    if (p !== "..") out.push(p);
    else if (!out.pop()) return null;
  }
  return out;
}

/** The folder a spec saved at specs/<specPath> sits in, as parts from the workspace's root. */
function specFolder(specPath: string): string[] | null {
  return normalized(["specs", ...specPath.split("/").slice(0, -1)]);
}

/** The workspace path (from its root, as GET /api/characters lists it) of the character
 * a spec saved at specs/<specPath> names: a bundled name as it is, a descriptor's path
 * resolved from the spec's folder (the spec loader's rule); null when it leads out of
 * the workspace. */
export function characterInWorkspace(ref: string, specPath: string): string | null {
  if (!isDescriptorRef(ref)) return ref;
  const folder = specFolder(specPath);
  const parts = folder && !ref.startsWith("/") ? normalized([...folder, ...ref.split("/")]) : null;
  return parts ? parts.join("/") : null;
}

/** How a spec saved at specs/<specPath> names the character at ``workspacePath``: a
 * bundled name as it is, a descriptor by its path from the spec's folder. */
export function characterRef(workspacePath: string, specPath: string): string {
  const folder = specFolder(specPath);
  if (!isDescriptorRef(workspacePath) || !folder) return workspacePath;
  const target = workspacePath.split("/");
  let common = 0;
  while (common < folder.length && common < target.length - 1 && folder[common] === target[common]) common++;
  return [...Array(folder.length - common).fill(".."), ...target.slice(common)].join("/");
}

/** The name the character routes take (``?name=``) for the spec's character. */
export function characterName(spec: SpecDraft, specPath: string): string {
  const ref = String(spec.character ?? "walker");
  return characterInWorkspace(ref, specPath) ?? ref; // leading out: the server says why
}

/** Keep the spec's character naming the same descriptor file when the spec is to be saved
 * at ``to`` instead of ``from`` (paths inside specs/); whether it changed. */
export function rebaseCharacter(spec: SpecDraft, from: string, to: string): boolean {
  const ref = spec.character;
  if (typeof ref !== "string" || !isDescriptorRef(ref)) return false;
  const file = characterInWorkspace(ref, from);
  if (file === null || specFolder(to) === null) return false;
  const moved = characterRef(file, to);
  if (moved === ref) return false;
  spec.character = moved;
  return true;
}

function isEmpty(v: unknown): boolean {
  return v === undefined || (Array.isArray(v) && v.length === 0) ||
    (v !== null && typeof v === "object" && !Array.isArray(v) && Object.keys(v as object).length === 0);
}

/** The state as sent to the server: undefined values dropped, empty sections and empty
 * error_reward / training / physics mappings left out (an empty section is an absent
 * one). Values the user left wrong (null, a string) are kept, for the server to name. */
export function cleanSpec(spec: SpecDraft): SpecDraft {
  const walk = (v: unknown, depth: number): unknown => {
    if (Array.isArray(v)) return v.map((x) => walk(x, depth + 1));
    if (v && typeof v === "object") {
      const out: Record<string, unknown> = {};
      for (const [k, x] of Object.entries(v)) {
        if (x === undefined) continue;
        const w = walk(x, depth + 1);
        // an empty inline initial_pose means every DoF at 0, not the default pose: kept
        if (isEmpty(w) && ((depth === 0 && k !== "initial_pose") || k === "error_reward")) continue;
        out[k] = w;
      }
      return out;
    }
    return v;
  };
  return walk(spec, 0) as SpecDraft;
}

/** Deep copy of plain JSON data. */
export function clone<T>(v: T): T {
  return JSON.parse(JSON.stringify(v));
}

/** A number input's text -> a value: "" -> null, a number, or the text (for the server to refuse). */
export function parseNumber(text: string): number | string | null {
  const t = text.trim();
  if (t === "") return null;
  const n = Number(t);
  return Number.isFinite(n) ? n : t;
}

/** A new real-time scalar, real-time position, or reward row with sensible defaults. */
export function newRealtimeInfo(label: string): Draft<RealtimeInfo> {
  return { label, min: 0.0, max: 1.0, generation: "random_at_episode_start" };
}
export function newRealtimePosition(label: string): Draft<RealtimePosition> {
  return { label, min: [0.2, 0.1, 0.8], max: [0.5, 0.4, 1.4], generation: "random_at_episode_start" };
}
export function newReward(label: string): Draft<Reward> {
  return { label, objective: "maximize", tol_min: 0.0, tol_max: 1.0, priority: 0.1 };
}

/** The bodies allowed to touch the ground: the spec's termination.allowed_contacts, or
 * the character's ground_ok when it has none. */
export function contactsOf(spec: SpecDraft, groundOk: string[]): Set<string> {
  const v = spec.termination?.allowed_contacts;
  return new Set(Array.isArray(v) ? v : groundOk);
}

/** Allow or forbid one body's ground contact; the list is left out (the character's
 * default) when it equals ground_ok, and written sorted, as anima.spec.to_dict does. */
export function setContact(spec: SpecDraft, body: string, allowed: boolean, groundOk: string[]): void {
  const now = contactsOf(spec, groundOk);
  if (allowed) now.add(body);
  else now.delete(body);
  const list = [...now].sort();
  const def = [...groundOk].sort();
  const t: Draft<Termination> = { ...(spec.termination ?? {}) };
  if (list.length === def.length && list.every((b, i) => b === def[i])) delete t.allowed_contacts;
  else t.allowed_contacts = list;
  if (Object.keys(t).length) spec.termination = t;
  else delete spec.termination;
}
