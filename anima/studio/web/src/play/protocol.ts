// The play socket's messages (docs/studio.md, "WebSocket /ws/play/{run}"), typed, with
// checks that turn an unexpected message into an error instead of a crash later.
import type { MeshData } from "../scene3d";

export type Vec3 = [number, number, number];
/** A body's world pose: x, y, z, qw, qx, qy, qz (MuJoCo's order). */
export type BodyPose = [number, number, number, number, number, number, number];

export interface ScalarItem {
  label: string;
  kind: "scalar";
  min: number;
  max: number;
  generation: string;
}

export interface PositionItem {
  label: string;
  kind: "position";
  min: Vec3;
  max: Vec3;
  generation: string;
  horizontal_only?: boolean;
}

export type Item = ScalarItem | PositionItem;

export interface Geom {
  name: string | null;
  type: string;
  size: Vec3;
  body: string | null;
  pos: Vec3;
  quat: [number, number, number, number];
  rgba: [number, number, number, number];
  mesh?: string;
}

export interface Hello {
  type: "hello";
  ctrl_dt: number;
  step: number;
  items: Item[];
  channels: string[];
  push: { impulse_s: number; max_force: number };
  bodies: string[];
  geoms: Geom[];
  meshes: Record<string, MeshData>;
}

export type TargetValue = number | Vec3;
/** A measured value: null right after a reset (and per coordinate for positions). */
export type MeasuredValue = number | null | (number | null)[];

export interface Frame {
  type: "frame";
  t: number;
  step: number;
  paused: boolean;
  bodies: Record<string, BodyPose>;
  targets: Record<string, TargetValue>;
  values: Record<string, MeasuredValue>;
  held: string[];
  episodes: number;
  falls: number;
  events: { episode_end: string; after_s: number }[];
}

export interface Ack {
  type: "ack";
  of: string;
}

export interface ErrorMsg {
  type: "error";
  error: string;
}

export type ServerMessage = Hello | Frame | Ack | ErrorMsg;

export type ClientMessage =
  | { type: "set"; label: string; value: number | number[] }
  | { type: "release"; label?: string }
  | { type: "pause" }
  | { type: "resume" }
  | { type: "reset" }
  | { type: "push"; force: Vec3 };

const KINDS = new Set(["hello", "frame", "ack", "error"]);

/** Parse one text message from the server; throws an Error with a one-line reason. */
export function parseServerMessage(text: string): ServerMessage {
  let data: unknown;
  try {
    data = JSON.parse(text);
  } catch {
    throw new Error("server sent a message that is not JSON");
  }
  if (typeof data !== "object" || data === null || Array.isArray(data)) {
    throw new Error("server sent a message that is not an object");
  }
  const type = (data as { type?: unknown }).type;
  if (typeof type !== "string" || !KINDS.has(type)) {
    throw new Error(`server sent an unknown message type: ${JSON.stringify(type)}`);
  }
  if (type === "hello") {
    const h = data as Partial<Hello>;
    if (!Array.isArray(h.items) || !Array.isArray(h.geoms) || typeof h.ctrl_dt !== "number") {
      throw new Error("server sent a hello without items, geoms or ctrl_dt");
    }
  } else if (type === "frame") {
    const f = data as Partial<Frame>;
    if (typeof f.bodies !== "object" || typeof f.targets !== "object" || typeof f.t !== "number") {
      throw new Error("server sent a frame without bodies, targets or t");
    }
  }
  return data as ServerMessage;
}

export const AXES = ["x", "y", "z"] as const;
export type Axis = (typeof AXES)[number];

/** The slider channels of an item: a scalar's label, or a position's label.x/.y/.z (only
 * x and y for a horizontal_only one), each with its range. */
export function channelsOf(item: Item): { channel: string; min: number; max: number; axis?: Axis }[] {
  if (item.kind === "scalar") return [{ channel: item.label, min: item.min, max: item.max }];
  const axes = item.horizontal_only ? AXES.slice(0, 2) : AXES;
  return axes.map((axis) => {
    const k = AXES.indexOf(axis);
    return { channel: `${item.label}.${axis}`, min: item.min[k], max: item.max[k], axis };
  });
}

/** One number of a target or measured value: the scalar itself, or coordinate ``axis`` of a
 * position; null when unknown. */
export function component(v: TargetValue | MeasuredValue | undefined, axis?: Axis): number | null {
  if (v === undefined || v === null) return null;
  if (Array.isArray(v)) {
    const x = axis === undefined ? null : v[AXES.indexOf(axis)];
    return typeof x === "number" && Number.isFinite(x) ? x : null;
  }
  return Number.isFinite(v) ? v : null;
}

/** A number for display: fixed decimals, "–" when unknown. */
export function fmt(v: number | null | undefined, digits = 2): string {
  return v === null || v === undefined || !Number.isFinite(v) ? "–" : v.toFixed(digits);
}

/** A position (or list of coordinates) for display: "(x, y, z)". */
export function fmtVec(v: TargetValue | MeasuredValue | undefined, digits = 2): string {
  if (!Array.isArray(v)) return fmt(v as number | null | undefined, digits);
  return `(${v.map((x) => fmt(x, digits)).join(", ")})`;
}

/** A slider step: about 1/200 of the range, rounded to 1, 2 or 5 × 10^k. */
export function sliderStep(min: number, max: number): number {
  const span = Math.abs(max - min);
  if (!(span > 0)) return 0.01;
  const raw = span / 200;
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  const m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

/** ``v`` limited to lo..hi. */
export function clamp(v: number, lo: number, hi: number): number {
  return Math.min(hi, Math.max(lo, v));
}
