// The exported page's play session: the studio server's /ws/play/{run} (anima/studio/play.py
// and routes/play.py) as a SocketLike in the page, so the studio's own Play view and client
// steer a simulation that runs here. It takes the client's messages (set, release, pause,
// resume, reset, push), checks them as the server does, and sends hello, frame, ack and
// error as the server does; an Engine (engine.ts: MuJoCo WASM and the ONNX graph) does the
// physics and the policy.
//
// One control step, as anima.env.Env.step: the controls of the latest evaluation act for
// ctrl_dt (the engine's substeps), then the graph runs on the new state with the targets
// held now, giving the next controls, the channels' current values and whether the state
// is a fall. An episode ends on a fall, at max_seconds or when the state diverges, and the
// next one starts at once from the manifest's init. A push holds its force on the root
// body for push.impulse_s (whole control steps, at least one); a reset or the episode's end
// ends it. Held targets stay held across episodes; a channel nothing holds takes its
// default (the manifest's channel_defaults: the page does not draw targets as training did).

import type { SocketLike } from "../play/client";
import type { BodyPose, Frame, Item, MeasuredValue, TargetValue, Vec3 } from "../play/protocol";
import { type Clock, realClock } from "../play/throttle";
import type { Manifest } from "./manifest";

export const MAX_PENDING = 32; // commands waiting for the next control step
export const MAX_FORCE = 5000; // N, per component of a push
export const MAX_VALUE = 1e6; // |target| accepted by "set"
export const MAX_LABEL = 100;
export const PAUSED_FRAME_MS = 100; // the frame interval while paused
export const MAX_LAG_S = 0.5; // further behind real time than this, the clock starts over
export const MAX_CATCHUP = 4; // control steps run at most per tick (a slow machine falls behind)
const TYPES = ["set", "release", "pause", "resume", "reset", "push"] as const;

/** What the policy graph gives for one state (float32, batch of one). */
export interface Evaluation {
  obs: Float32Array;
  actions: Float32Array;
  /** The real-time channels' current values. */
  values: Float32Array;
  fallen: boolean;
}

/** The simulation and the policy behind the session (engine.ts; a fake one in the tests). */
export interface Engine {
  /** Run the graph on the current state with ``targets`` (one per channel); its controls
   * are kept for the next advance(). */
  evaluate(targets: Float32Array): Promise<Evaluation>;
  /** One control step with the latest evaluation's controls; false when the state diverged. */
  advance(): boolean;
  /** Start again from (qpos, qvel), by default the manifest's init, with no applied force. */
  reset(qpos?: ArrayLike<number>, qvel?: ArrayLike<number>): void;
  /** Hold ``force`` (N, world frame, at its centre of mass) on body ``body``. */
  setForce(body: number, force: Vec3): void;
  /** Body ``id``'s world pose: x, y, z, qw, qx, qy, qz. */
  pose(id: number): BodyPose;
  qpos(): number[];
  qvel(): number[];
}

/** One control step as the test hook's step(n) reports it: the state it started from
 * (qpos), the observation there and the action taken (as tests/_web_reference.py's). */
export interface StepRecord {
  obs: number[];
  actions: number[];
  qpos: number[];
}

export class BadMessage extends Error {}

type SetMsg = { type: "set"; label: string; value: number | number[] };
type Command =
  | SetMsg
  | { type: "release"; label?: string }
  | { type: "pause" }
  | { type: "resume" }
  | { type: "reset" }
  | { type: "push"; force: Vec3 };

function finite(v: unknown, limit: number): v is number {
  return typeof v === "number" && Number.isFinite(v) && Math.abs(v) <= limit;
}

/** One client message -> a command, or BadMessage with the server's one-line reasons. */
export function parseCommand(raw: unknown): Command {
  if (typeof raw !== "string") throw new BadMessage("message must be JSON text");
  let data: unknown;
  try {
    data = JSON.parse(raw);
  } catch {
    throw new BadMessage("message is not JSON");
  }
  if (typeof data !== "object" || data === null || Array.isArray(data)) {
    throw new BadMessage('message must be a JSON object with a "type"');
  }
  const msg = data as Record<string, unknown>;
  const type = msg.type;
  if (!TYPES.includes(type as (typeof TYPES)[number])) {
    throw new BadMessage(`type: must be one of ${TYPES.join(", ")} (got ${JSON.stringify(type ?? null)})`);
  }
  const allowed: Record<string, string[]> = {
    set: ["type", "label", "value"], release: ["type", "label"], push: ["type", "force"],
    pause: ["type"], resume: ["type"], reset: ["type"],
  };
  for (const k of Object.keys(msg)) {
    if (!allowed[type as string].includes(k)) throw new BadMessage(`${k}: Extra inputs are not permitted`);
  }
  const label = msg.label;
  if (type === "set" || (type === "release" && label !== undefined && label !== null)) {
    if (typeof label !== "string") throw new BadMessage("label: Input should be a valid string");
    if (label.length > MAX_LABEL) throw new BadMessage(`label: String should have at most ${MAX_LABEL} characters`);
  }
  if (type === "set") {
    const v = msg.value;
    const ok = finite(v, MAX_VALUE) ||
      (Array.isArray(v) && v.length >= 2 && v.length <= 3 && v.every((x) => finite(x, MAX_VALUE)));
    if (!ok) throw new BadMessage(`value: must be a finite number or 2-3 of them, each at most ${MAX_VALUE} in size`);
    return { type, label: label as string, value: v as number | number[] };
  }
  if (type === "release") return label === undefined || label === null ? { type } : { type, label: label as string };
  if (type === "push") {
    const f = msg.force;
    if (!Array.isArray(f) || f.length !== 3 || !f.every((x) => finite(x, MAX_FORCE))) {
      throw new BadMessage(`force: must be 3 finite numbers, each at most ${MAX_FORCE} in size`);
    }
    return { type, force: f as Vec3 };
  }
  return { type } as Command;
}

function deferred(): { promise: Promise<void>; resolve: () => void; reject: (e: Error) => void } {
  let resolve!: () => void;
  let reject!: (e: Error) => void;
  const promise = new Promise<void>((res, rej) => {
    resolve = res;
    reject = rej;
  });
  promise.catch(() => undefined); // a failure is reported where it is awaited, and as an error message
  return { promise, resolve, reject };
}

function round5(v: number): number {
  return Math.round(v * 1e5) / 1e5;
}

/** A moving count per wall second: (last - first) / time between them over a window. */
export class Rate {
  private samples: [number, number][] = [];
  constructor(readonly windowMs = 2000) {}
  add(now: number, total: number): void {
    this.samples.push([now, total]);
    while (this.samples.length > 2 && this.samples[0][0] < now - this.windowMs) this.samples.shift();
  }
  value(now: number): number {
    const s = this.samples;
    if (s.length < 2 || now - s[s.length - 1][0] > this.windowMs) return 0;
    const dt = s[s.length - 1][0] - s[0][0];
    return dt > 0 ? ((s[s.length - 1][1] - s[0][1]) * 1000) / dt : 0;
  }
}

export interface LocalSessionOptions {
  clock?: Clock;
  /** Nothing advances on its own: step(n) does (the deterministic test mode). */
  manual?: boolean;
  /** Start once this settles (the previous session on the same engine: a reconnect). */
  after?: Promise<unknown>;
}

export class LocalSession implements SocketLike {
  readyState = 0;
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string; wasClean?: boolean }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;

  readonly manual: boolean;
  paused = false;
  /** Simulated seconds into the current episode (whole control steps). */
  t = 0;
  /** Control steps since the session started. */
  steps = 0;
  episodes = 0;
  falls = 0;
  /** Held targets by channel. */
  holds: Record<string, number> = {};
  /** The latest error (a step that threw), also sent as an error message. */
  lastError: string | null = null;
  /** Simulated seconds per wall second, control steps per wall second. */
  readonly simRate = new Rate();

  private readonly clock: Clock;
  private readonly dt: number;
  private readonly dtMs: number;
  private readonly maxSteps: number;
  private readonly scalars: string[];
  private readonly positions = new Map<string, Item & { kind: "position" }>();
  private readonly rootId: number;
  private readonly ids: number[];
  private pending: Command[] = [];
  private current: Evaluation | null = null; // of the current state: the next step's action
  private values: Float32Array | null = null; // null: unknown (a new episode, no step yet)
  private pushSteps = 0;
  private epSteps = 0;
  private chain: Promise<unknown> = Promise.resolve();
  private readonly started = deferred();
  private timer: unknown = null;
  private clockStart = 0;
  private ticks = 0;
  private closed = false;

  constructor(private readonly engine: Engine, readonly manifest: Manifest, opts: LocalSessionOptions = {}) {
    this.clock = opts.clock ?? realClock;
    this.manual = opts.manual ?? false;
    this.dt = manifest.ctrl_dt;
    this.dtMs = manifest.ctrl_dt * 1000;
    this.maxSteps = manifest.max_steps ?? Math.round(manifest.max_seconds / manifest.ctrl_dt);
    const items = manifest.hello.items;
    this.scalars = items.filter((i) => i.kind === "scalar").map((i) => i.label);
    for (const i of items) if (i.kind === "position") this.positions.set(i.label, i);
    this.rootId = manifest.body_ids[manifest.follow_body];
    this.ids = manifest.hello.bodies.map((b) => manifest.body_ids[b]);
    if (opts.after) this.chain = opts.after.catch(() => undefined);
    queueMicrotask(() => this.open());
  }

  /** Settles when no step or command is under way. */
  idle(): Promise<unknown> {
    return this.chain;
  }

  // -- the socket's side ------------------------------------------------------------

  private open(): void {
    if (this.closed) return;
    this.readyState = 1;
    this.onopen?.({});
    this.emit(this.manifest.hello);
    const first = this.serial(async () => {
      this.engine.reset();
      await this.evaluate();
      this.emit(this.frame([]));
    });
    first.then(() => {
      this.started.resolve();
      if (!this.manual) this.schedule(0);
    }, (err: Error) => {
      this.lastError = `simulation: ${err.name}: ${err.message}`;
      this.emit({ type: "error", error: this.lastError });
      this.started.reject(err);
    });
  }

  /** Resolves once the first state is evaluated and its frame sent; rejects when that fails. */
  ready(): Promise<void> {
    return this.started.promise;
  }

  send(data: string): void {
    if (this.readyState !== 1) return;
    try {
      const cmd = parseCommand(data);
      this.check(cmd);
      if (this.pending.length >= MAX_PENDING) {
        throw new BadMessage(`too many commands waiting (${MAX_PENDING}): wait for the next frame`);
      }
      this.pending.push(cmd);
      this.emit({ type: "ack", of: cmd.type });
    } catch (err) {
      if (!(err instanceof BadMessage)) throw err;
      this.emit({ type: "error", error: err.message });
    }
  }

  close(code = 1000, reason = ""): void {
    if (this.closed) return;
    this.closed = true;
    if (this.timer !== null) this.clock.clearTimeout(this.timer);
    this.timer = null;
    this.readyState = 3;
    queueMicrotask(() => this.onclose?.({ code, reason, wasClean: true }));
  }

  private emit(msg: unknown): void {
    const text = JSON.stringify(msg);
    queueMicrotask(() => {
      if (!this.closed) this.onmessage?.({ data: text });
    });
  }

  /** Run ``fn`` after every step or command already under way (one at a time). */
  private serial<T>(fn: () => Promise<T>): Promise<T> {
    const next = this.chain.then(fn);
    this.chain = next.catch(() => undefined);
    return next;
  }

  // -- commands -------------------------------------------------------------------------

  private known(): string {
    const labels = [...this.scalars, ...this.positions.keys()];
    return labels.length ? `its real-time labels: ${labels.join(", ")}` : "it has no real-time items";
  }

  private check(cmd: Command): void {
    if (cmd.type === "set") this.holdsOf(cmd);
    else if (cmd.type === "release" && cmd.label !== undefined) {
      const l = cmd.label;
      if (!this.scalars.includes(l) && !this.positions.has(l) && !this.manifest.channels.includes(l)) {
        throw new BadMessage(`label: not a real-time item of this run (${this.known()})`);
      }
    }
  }

  /** The channels a "set" holds and their values (play.py's _holds_of). */
  private holdsOf(msg: SetMsg): Record<string, number> {
    const { label, value } = msg;
    const vec = Array.isArray(value) ? value : null;
    if (this.scalars.includes(label)) {
      if (vec) throw new BadMessage(`value: ${label} is a scalar: give one number`);
      return { [label]: value as number };
    }
    const item = this.positions.get(label);
    if (item) {
      if (!vec) {
        throw new BadMessage(`value: ${label} is a position: give [x, y, z] (or [x, y] for a horizontal target), or set ${label}.x`);
      }
      if (vec.length === 2) {
        if (!item.horizontal_only) throw new BadMessage(`value: ${label} is not horizontal_only: give [x, y, z]`);
        return { [`${label}.x`]: vec[0], [`${label}.y`]: vec[1] };
      }
      return { [`${label}.x`]: vec[0], [`${label}.y`]: vec[1], [`${label}.z`]: vec[2] };
    }
    const dot = label.lastIndexOf(".");
    const base = label.slice(0, dot);
    const coord = label.slice(dot + 1);
    if (dot > 0 && this.positions.has(base) && ["x", "y", "z"].includes(coord)) {
      if (vec) throw new BadMessage(`value: ${label} is one coordinate: give one number`);
      return { [label]: value as number };
    }
    throw new BadMessage(`label: ${JSON.stringify(label)} is not a real-time item of this run (${this.known()})`);
  }

  private async apply(cmd: Command): Promise<void> {
    switch (cmd.type) {
      case "set":
        Object.assign(this.holds, this.holdsOf(cmd));
        break;
      case "release":
        if (cmd.label === undefined) this.holds = {};
        else {
          const l = cmd.label;
          for (const k of Object.keys(this.holds)) {
            if (k === l || k.slice(0, k.lastIndexOf(".")) === l) delete this.holds[k];
          }
        }
        break;
      case "pause":
        this.paused = true;
        break;
      case "resume":
        this.paused = false;
        break;
      case "reset":
        await this.newEpisode();
        break;
      case "push":
        this.engine.setForce(this.rootId, cmd.force);
        this.pushSteps = Math.max(1, Math.round(this.manifest.hello.push.impulse_s / this.dt));
        break;
    }
  }

  private async applyPending(): Promise<void> {
    const cmds = this.pending;
    this.pending = [];
    for (const c of cmds) await this.apply(c);
  }

  // -- stepping ---------------------------------------------------------------------------

  /** The target of every channel: the held value, else the channel's default. */
  targets(): Float32Array {
    const ch = this.manifest.channels;
    const out = new Float32Array(ch.length);
    for (let k = 0; k < ch.length; k++) out[k] = ch[k] in this.holds ? this.holds[ch[k]] : this.manifest.channel_defaults[k];
    return out;
  }

  private async evaluate(): Promise<Evaluation> {
    this.current = await this.engine.evaluate(this.targets());
    return this.current;
  }

  private async newEpisode(qpos?: ArrayLike<number>, qvel?: ArrayLike<number>): Promise<void> {
    this.engine.reset(qpos, qvel);
    this.t = 0;
    this.epSteps = 0;
    this.pushSteps = 0;
    this.values = null;
    await this.evaluate();
  }

  /** One control step (the commands waiting first); its record and the frame sent. */
  private async stepOnce(): Promise<StepRecord> {
    await this.applyPending();
    const acted = this.current ?? (await this.evaluate());
    const record: StepRecord = { obs: Array.from(acted.obs), actions: Array.from(acted.actions), qpos: this.engine.qpos() };
    const ok = this.engine.advance();
    this.steps++;
    this.epSteps++;
    this.t = this.epSteps * this.dt;
    let end: string | null = null;
    if (!ok) end = "diverged";
    else {
      const next = await this.evaluate();
      this.values = next.values;
      if (next.fallen) end = "fell";
      else if (this.epSteps >= this.maxSteps) end = "time limit";
    }
    if (this.pushSteps > 0) {
      this.pushSteps = end ? 0 : this.pushSteps - 1;
      if (this.pushSteps === 0 && !end) this.engine.setForce(this.rootId, [0, 0, 0]);
    }
    const events = [];
    if (end) {
      this.episodes++;
      if (end === "fell") this.falls++;
      events.push({ episode_end: end, after_s: Math.round(this.t * 1000) / 1000 });
      const values = this.values;
      await this.newEpisode();
      this.values = end === "diverged" ? null : values; // the frame shows the last state's values
    }
    this.simRate.add(this.clock.now(), this.steps * this.dt);
    this.emit(this.frame(events));
    if (end) this.values = null;
    return record;
  }

  private async stepSafely(): Promise<StepRecord | null> {
    try {
      return await this.stepOnce();
    } catch (err) {
      const msg = `simulation: ${(err as Error).name}: ${(err as Error).message}`;
      this.lastError = msg;
      this.emit({ type: "error", error: msg });
      return null;
    }
  }

  /** Advance ``n`` control steps (whatever the mode, paused or not): one record each. */
  step(n = 1): Promise<StepRecord[]> {
    return this.serial(async () => {
      const out: StepRecord[] = [];
      for (let i = 0; i < n; i++) {
        const r = await this.stepSafely();
        if (r === null) break;
        out.push(r);
      }
      return out;
    });
  }

  /** Continue from (qpos, qvel): a new episode there (the test hook's setState). */
  setState(qpos: ArrayLike<number>, qvel: ArrayLike<number>): Promise<void> {
    return this.serial(async () => {
      await this.newEpisode(qpos, qvel);
      this.emit(this.frame([]));
    });
  }

  /** Hold a target now (not at the next step), the current state evaluated again with it:
   * the test hook's hold(label, value). */
  hold(label: string, value: number | number[]): Promise<void> {
    return this.serial(async () => {
      const cmd: SetMsg = { type: "set", label, value };
      Object.assign(this.holds, this.holdsOf(cmd));
      await this.evaluate();
    });
  }

  // -- real time ----------------------------------------------------------------------------

  private schedule(ms: number): void {
    if (this.closed || this.manual) return;
    this.timer = this.clock.setTimeout(() => void this.tick().then((wait) => this.schedule(wait)), Math.max(0, ms));
  }

  /** Run the control steps wall time asks for since the clock started (at most
   * MAX_CATCHUP; further behind than MAX_LAG_S it starts over) and return the ms until
   * the next one is due. Paused: the commands, a frame, and 100 ms. */
  async tick(): Promise<number> {
    if (this.closed) return PAUSED_FRAME_MS;
    if (this.paused) {
      await this.serial(async () => {
        await this.applyPending();
        this.emit(this.frame([]));
      });
      this.restartClock();
      return PAUSED_FRAME_MS;
    }
    const now = this.clock.now();
    if (this.ticks === 0 && this.clockStart === 0) this.restartClock();
    let due = Math.floor((now - this.clockStart) / this.dtMs) - this.ticks;
    if (due * this.dt > MAX_LAG_S) {
      this.restartClock();
      due = 1;
    }
    for (let i = 0; i < Math.min(due, MAX_CATCHUP); i++) {
      await this.serial(() => this.stepSafely());
      this.ticks++;
      if (this.paused || this.closed) break;
    }
    if (due > MAX_CATCHUP) this.ticks += due - MAX_CATCHUP; // not run: wall time went on without them
    return this.clockStart + (this.ticks + 1) * this.dtMs - this.clock.now();
  }

  private restartClock(): void {
    this.clockStart = this.clock.now() - this.dtMs; // the next tick is due now
    this.ticks = 0;
  }

  // -- frames -------------------------------------------------------------------------------

  private byItem(arr: ArrayLike<number> | null): Record<string, number | null | (number | null)[]> {
    const out: Record<string, number | null | (number | null)[]> = {};
    const num = (v: number | undefined) => (arr === null || v === undefined || !Number.isFinite(v) ? null : round5(v));
    let k = 0;
    for (const label of this.scalars) out[label] = num(arr?.[k++]);
    for (const label of this.positions.keys()) {
      out[label] = [num(arr?.[k]), num(arr?.[k + 1]), num(arr?.[k + 2])];
      k += 3;
    }
    return out;
  }

  frame(events: { episode_end: string; after_s: number }[]): Frame {
    const bodies: Record<string, BodyPose> = {};
    this.manifest.hello.bodies.forEach((name, i) => {
      bodies[name] = this.engine.pose(this.ids[i]).map(round5) as BodyPose;
    });
    return {
      type: "frame", t: Math.round(this.t * 1e4) / 1e4, step: this.steps, paused: this.paused, bodies,
      targets: this.byItem(this.targets()) as Record<string, TargetValue>,
      values: this.byItem(this.values) as Record<string, MeasuredValue>,
      held: Object.keys(this.holds).sort(), episodes: this.episodes, falls: this.falls, events,
    };
  }
}
