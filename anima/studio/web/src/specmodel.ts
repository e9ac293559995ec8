// Pure functions over the spec's YAML form (the object anima.spec.to_dict returns):
// derived reward terms, error paths -> fields, symmetry and locks toggles, the
// initial pose, and cleaning the state before it is sent.

export type SpecForm = Record<string, any>;

export const ERROR_DEFAULTS = { tol_min: 0.2, tol_max: 2.0, priority: 0.3 };
export const GENERATIONS = ["random_at_episode_start", "sweep", "random_during_episode"] as const;
export const REALTIME_SECTIONS = ["realtime_info", "realtime_positions"] as const;
export type RealtimeSection = (typeof REALTIME_SECTIONS)[number];

export interface RewardRow {
  name: string; // the term's name as the trainer reports it (Rewards/<name>)
  label: string;
  objective: "maximize" | "minimize";
  tol_min: number | null;
  tol_max: number | null;
  priority: number | null;
  auto: boolean;
  /** where its tolerances live: "rewards[i]" or "realtime_info[i].error_reward" */
  path: string;
  source: [RealtimeSection, number] | null;
  index: number; // index in rewards[] (manual) or in its section (auto)
}

/** Every reward term, as anima.spec.Spec.reward_terms derives them: the manual rewards
 * in order, then one auto `<Label>Error` term per real-time item (realtime_info first),
 * with the item's error_reward (or the defaults); repeated names get #2, #3. */
export function rewardRows(spec: SpecForm): RewardRow[] {
  const rows: RewardRow[] = [];
  (spec.rewards ?? []).forEach((r: any, i: number) => {
    rows.push({
      name: String(r?.label ?? ""), label: String(r?.label ?? ""), objective: r?.objective ?? "maximize",
      tol_min: r?.tol_min ?? null, tol_max: r?.tol_max ?? null, priority: r?.priority ?? null,
      auto: false, path: `rewards[${i}]`, source: null, index: i,
    });
  });
  for (const section of REALTIME_SECTIONS) {
    (spec[section] ?? []).forEach((it: any, i: number) => {
      const e = it?.error_reward ?? {};
      rows.push({
        name: `${it?.label ?? ""}Error`, label: String(it?.label ?? ""), objective: "minimize",
        tol_min: e.tol_min ?? ERROR_DEFAULTS.tol_min, tol_max: e.tol_max ?? ERROR_DEFAULTS.tol_max,
        priority: e.priority ?? ERROR_DEFAULTS.priority,
        auto: true, path: `${section}[${i}].error_reward`, source: [section, i], index: i,
      });
    });
  }
  const seen = new Map<string, number>();
  for (const r of rows) {
    const n = (seen.get(r.name) ?? 0) + 1;
    seen.set(r.name, n);
    if (n > 1) r.name = `${r.name}#${n}`;
  }
  return rows;
}

/** Set one of an auto term's error_reward values (null: back to its default). */
export function setErrorReward(spec: SpecForm, section: RealtimeSection, i: number,
  key: "tol_min" | "tol_max" | "priority", value: number | null): void {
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
export function setSymmetry(spec: SpecForm, pair: string, mode: "S" | "A", checked: boolean): void {
  const sym: Record<string, string> = { ...(spec.symmetry ?? {}) };
  if (checked) sym[pair] = mode;
  else if ((sym[pair] ?? "none").toUpperCase() === mode) delete sym[pair];
  for (const k of Object.keys(sym)) if (sym[k] === "none" || sym[k] == null) delete sym[k];
  if (Object.keys(sym).length) spec.symmetry = sym;
  else delete spec.symmetry;
}

export function symmetryOf(spec: SpecForm, pair: string): "S" | "A" | "none" {
  const v = spec.symmetry?.[pair];
  if (typeof v === "string" && (v.toUpperCase() === "S" || v.toUpperCase() === "A")) return v.toUpperCase() as "S" | "A";
  return "none";
}

const LOCK_WORDS: Record<string, "rotation" | "translation"> = {
  r: "rotation", rotation: "rotation", t: "translation", translation: "translation",
};

export function locksOf(spec: SpecForm, body: string): Set<"rotation" | "translation"> {
  const v = spec.locks?.[body];
  const list = typeof v === "string" ? [v] : Array.isArray(v) ? v : [];
  const out = new Set<"rotation" | "translation">();
  for (const k of list) if (typeof k === "string" && LOCK_WORDS[k.toLowerCase()]) out.add(LOCK_WORDS[k.toLowerCase()]);
  return out;
}

/** Locks checkboxes: R (rotation) and T (translation) per body, canonical order. */
export function setLock(spec: SpecForm, body: string, kind: "rotation" | "translation", checked: boolean): void {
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
export function applyInitialPose(spec: SpecForm, choice: PoseChoice, specPath = ""): void {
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

function isEmpty(v: unknown): boolean {
  return v === undefined || (Array.isArray(v) && v.length === 0) ||
    (v !== null && typeof v === "object" && !Array.isArray(v) && Object.keys(v as object).length === 0);
}

/** The state as sent to the server: undefined values dropped, empty sections and empty
 * error_reward / training / physics mappings left out (an empty section is an absent
 * one). Values the user left wrong (null, a string) are kept, for the server to name. */
export function cleanSpec(spec: SpecForm): SpecForm {
  const walk = (v: any, depth: number): any => {
    if (Array.isArray(v)) return v.map((x) => walk(x, depth + 1));
    if (v && typeof v === "object") {
      const out: Record<string, any> = {};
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
  return walk(spec, 0);
}

/** Deep copy of plain JSON data. */
export function clone<T>(v: T): T {
  return JSON.parse(JSON.stringify(v));
}

/** Deep equality of plain JSON data (key order ignored). */
export function sameData(a: any, b: any): boolean {
  if (a === b) return true;
  if (Array.isArray(a) || Array.isArray(b)) {
    return Array.isArray(a) && Array.isArray(b) && a.length === b.length && a.every((x, i) => sameData(x, b[i]));
  }
  if (a && b && typeof a === "object" && typeof b === "object") {
    const ka = Object.keys(a), kb = Object.keys(b);
    return ka.length === kb.length && ka.every((k) => Object.prototype.hasOwnProperty.call(b, k) && sameData(a[k], b[k]));
  }
  return false;
}

/** A number input's text -> a value: "" -> null, a number, or the text (for the server to refuse). */
export function parseNumber(text: string): number | string | null {
  const t = text.trim();
  if (t === "") return null;
  const n = Number(t);
  return Number.isFinite(n) ? n : t;
}

/** A new real-time scalar, real-time position, or reward row with sensible defaults. */
export function newRealtimeInfo(label: string): SpecForm {
  return { label, min: 0.0, max: 1.0, generation: "random_at_episode_start" };
}
export function newRealtimePosition(label: string): SpecForm {
  return { label, min: [0.2, 0.1, 0.8], max: [0.5, 0.4, 1.4], generation: "random_at_episode_start" };
}
export function newReward(label: string): SpecForm {
  return { label, objective: "maximize", tol_min: 0.0, tol_max: 1.0, priority: 0.1 };
}

/** The bodies allowed to touch the ground: the spec's termination.allowed_contacts, or
 * the character's ground_ok when it has none. */
export function contactsOf(spec: SpecForm, groundOk: string[]): Set<string> {
  const v = spec.termination?.allowed_contacts;
  return new Set(Array.isArray(v) ? v : groundOk);
}

/** Allow or forbid one body's ground contact; the list is left out (the character's
 * default) when it equals ground_ok, and written sorted, as anima.spec.to_dict does. */
export function setContact(spec: SpecForm, body: string, allowed: boolean, groundOk: string[]): void {
  const now = contactsOf(spec, groundOk);
  if (allowed) now.add(body);
  else now.delete(body);
  const list = [...now].sort();
  const def = [...groundOk].sort();
  const t: Record<string, any> = { ...(spec.termination ?? {}) };
  if (list.length === def.length && list.every((b, i) => b === def[i])) delete t.allowed_contacts;
  else t.allowed_contacts = list;
  if (Object.keys(t).length) spec.termination = t;
  else delete spec.termination;
}
