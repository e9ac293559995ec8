// The exported folder's manifest, anima-web.json (written by `anima export RUN --web OUT`,
// anima/web_export.py): what the page needs besides scene.xml and policy.onnx.
import type { Hello } from "../play/protocol";

export const FORMAT = "anima-web";
export const FORMAT_VERSION = 1;

export interface Manifest {
  format: typeof FORMAT;
  format_version: number;
  /** The MuJoCo version the run was trained and exported with (the Python package's). */
  mujoco_python: string;
  ctrl_dt: number;
  sim_dt: number;
  /** mj_step calls per control step (ctrl_dt / sim_dt). */
  substeps: number;
  nq: number;
  nv: number;
  nu: number;
  nbody: number;
  nsensordata: number;
  /** Where every episode starts. */
  init: { qpos: number[]; qvel: number[] };
  /** An episode longer than this ends ("time limit"). */
  max_seconds: number;
  /** The same as control steps (round(max_seconds / ctrl_dt)). */
  max_steps?: number;
  /** Beyond these |qpos| or |qvel| the state has diverged (anima.physics.cpu's). */
  diverged?: { qpos_abs_max: number; qvel_abs_max: number };
  /** The model: its file, its initial keyframe, and the fields in which scene.xml as
   * MuJoCo loads it differs from the model Python built (6-digit numbers in the MJCF, a
   * connect lock's anchor): written into the model after loading it. */
  scene?: { file?: string; keyframe?: string; patches?: Record<string, number[]> };
  /** The policy's real-time channels, in the graph's target order ("CoMVelX", "LeftHand.x", ...). */
  channels: string[];
  /** The target of each channel nothing holds. */
  channel_defaults: number[];
  /** Model body ids of the drawn bodies, by name (hello.bodies). */
  body_ids: Record<string, number>;
  /** The body the camera follows and a push shoves (the character's root). */
  follow_body: string;
  /** The studio server's first message for this run, as it sends it. */
  hello: Hello;
}

function fail(what: string): never {
  throw new Error(`anima-web.json: ${what}`);
}

function isNumList(v: unknown, n?: number): v is number[] {
  return Array.isArray(v) && (n === undefined || v.length === n) && v.every((x) => typeof x === "number" && Number.isFinite(x));
}

/** The manifest ``data`` checked: the fields the page reads, each with its type and size;
 * throws an Error with a one-line reason. */
export function checkManifest(data: unknown): Manifest {
  if (typeof data !== "object" || data === null || Array.isArray(data)) fail("not a JSON object");
  const m = data as Record<string, unknown>;
  if (m.format !== FORMAT) fail(`format must be "${FORMAT}" (got ${JSON.stringify(m.format)})`);
  if (m.format_version !== FORMAT_VERSION) {
    fail(`format_version ${JSON.stringify(m.format_version)} is not the one this page reads (${FORMAT_VERSION}): export the run again`);
  }
  for (const k of ["ctrl_dt", "sim_dt", "max_seconds"]) {
    if (typeof m[k] !== "number" || !((m[k] as number) > 0)) fail(`${k} must be a positive number`);
  }
  for (const k of ["substeps", "nq", "nv", "nu", "nbody", "nsensordata"]) {
    if (!Number.isInteger(m[k]) || (m[k] as number) < 0) fail(`${k} must be a whole number`);
  }
  if ((m.substeps as number) < 1) fail("substeps must be at least 1");
  const init = m.init as { qpos?: unknown; qvel?: unknown } | undefined;
  if (!init || !isNumList(init.qpos, m.nq as number)) fail(`init.qpos must be ${m.nq} numbers`);
  if (!isNumList(init.qvel, m.nv as number)) fail(`init.qvel must be ${m.nv} numbers`);
  if (!Array.isArray(m.channels) || !m.channels.every((c) => typeof c === "string")) fail("channels must be a list of names");
  if (!isNumList(m.channel_defaults, (m.channels as string[]).length)) fail("channel_defaults must be one number per channel");
  const ids = m.body_ids as Record<string, unknown> | undefined;
  if (typeof ids !== "object" || ids === null) fail("body_ids must map body names to ids");
  for (const [name, id] of Object.entries(ids)) {
    if (!Number.isInteger(id) || (id as number) < 0 || (id as number) >= (m.nbody as number)) fail(`body_ids.${name} must be a body id below ${m.nbody}`);
  }
  if (typeof m.follow_body !== "string" || !(m.follow_body in ids)) fail("follow_body must be one of body_ids");
  const hello = m.hello as Partial<Hello> | undefined;
  if (!hello || hello.type !== "hello" || !Array.isArray(hello.items) || !Array.isArray(hello.geoms) || !Array.isArray(hello.bodies)) {
    fail("hello must be the studio's hello message (items, geoms, bodies)");
  }
  for (const b of hello.bodies as string[]) if (!(b in ids)) fail(`hello.bodies: ${b} is not in body_ids`);
  return m as unknown as Manifest;
}
