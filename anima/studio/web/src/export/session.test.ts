import { describe, expect, it } from "vitest";
import { FakeClock } from "../play/fakeclock";
import type { BodyPose, Hello, Vec3 } from "../play/protocol";
import type { Manifest } from "./manifest";
import { checkManifest } from "./manifest";
import { type Engine, type Evaluation, LocalSession, MAX_CATCHUP, MAX_PENDING, Rate, parseCommand } from "./session";

// A run with one scalar (Speed), one 3D position (Hand) and one horizontal position (Goal).
const HELLO: Hello = {
  type: "hello", ctrl_dt: 0.025, step: 1234,
  items: [
    { label: "Speed", kind: "scalar", min: 0, max: 3, generation: "sweep" },
    { label: "Hand", kind: "position", min: [0, 0, 1], max: [1, 1, 2], generation: "random_at_episode_start" },
    { label: "Goal", kind: "position", min: [-5, -5, 0], max: [5, 5, 0], generation: "random_at_episode_start", horizontal_only: true },
  ],
  channels: ["Speed", "Hand.x", "Hand.y", "Hand.z", "Goal.x", "Goal.y", "Goal.z"],
  push: { impulse_s: 0.1, max_force: 5000 }, bodies: ["pelvis", "head"], geoms: [], meshes: {},
};

const MANIFEST: Manifest = checkManifest({
  format: "anima-web", format_version: 1, mujoco_python: "4.0.1", ctrl_dt: 0.025, sim_dt: 0.005, substeps: 5,
  nq: 2, nv: 2, nu: 1, nbody: 3, nsensordata: 0, init: { qpos: [0, 1], qvel: [0, 0] }, max_seconds: 0.25,
  channels: HELLO.channels, channel_defaults: [1, 0.5, 0.5, 1.5, 0, 0, 0],
  body_ids: { pelvis: 1, head: 2 }, follow_body: "pelvis", hello: HELLO,
});

/** An engine whose state is a step counter: evaluate echoes the targets as obs and values. */
class FakeEngine implements Engine {
  stepped = 0;
  resets: (number[] | undefined)[] = [];
  targets: number[][] = [];
  forces: [number, Vec3][] = [];
  fallAt = new Set<number>(); // evaluations (counted from 1) that report a fall
  divergeAt = new Set<number>();
  evaluations = 0;
  async evaluate(targets: Float32Array): Promise<Evaluation> {
    this.evaluations++;
    this.targets.push(Array.from(targets));
    return {
      obs: Float32Array.from([this.stepped, ...targets]),
      actions: Float32Array.from([this.stepped * 10]),
      values: Float32Array.from(targets, (t) => t + 0.25),
      fallen: this.fallAt.has(this.evaluations),
    };
  }
  advance(): boolean {
    this.stepped++;
    return !this.divergeAt.has(this.stepped);
  }
  reset(qpos?: ArrayLike<number>): void {
    this.resets.push(qpos ? Array.from(qpos) : undefined);
  }
  setForce(body: number, force: Vec3): void {
    this.forces.push([body, force]);
  }
  pose(id: number): BodyPose {
    return [id, this.stepped, 1.234567891, 1, 0, 0, 0];
  }
  qpos(): number[] {
    return [this.stepped, 1];
  }
  qvel(): number[] {
    return [0, 0];
  }
}

const flush = () => new Promise((r) => setTimeout(r, 0));

async function open(opts: { manual?: boolean; clock?: FakeClock } = {}) {
  const engine = new FakeEngine();
  const clock = opts.clock ?? new FakeClock();
  const s = new LocalSession(engine, MANIFEST, { manual: opts.manual ?? true, clock });
  const got: any[] = [];
  s.onmessage = (ev) => got.push(JSON.parse(ev.data as string));
  let opened = false;
  s.onopen = () => (opened = true);
  await s.ready();
  await flush();
  expect(opened).toBe(true);
  const frames = () => got.filter((m) => m.type === "frame");
  const send = async (msg: unknown) => {
    got.length = 0;
    s.send(typeof msg === "string" ? msg : JSON.stringify(msg));
    await flush();
    return got[got.length - 1];
  };
  return { s, engine, clock, got, frames, send };
}

describe("LocalSession", () => {
  it("sends the manifest's hello, then a frame of the first state", async () => {
    const { s, engine, got } = await open();
    expect(s.readyState).toBe(1);
    expect(got[0]).toEqual(HELLO);
    const f = got[1];
    expect(f).toMatchObject({ type: "frame", t: 0, step: 0, paused: false, held: [], episodes: 0, falls: 0, events: [] });
    expect(f.bodies.pelvis).toEqual([1, 0, 1.23457, 1, 0, 0, 0]); // body id 1, rounded to 1e-5
    expect(f.bodies.head[0]).toBe(2);
    // unheld channels take their defaults; no value is measured before a step
    expect(f.targets).toEqual({ Speed: 1, Hand: [0.5, 0.5, 1.5], Goal: [0, 0, 0] });
    expect(f.values).toEqual({ Speed: null, Hand: [null, null, null], Goal: [null, null, null] });
    expect(engine.resets).toEqual([undefined]);
    expect(engine.evaluations).toBe(1);
  });

  it("acks what the server accepts and refuses what it refuses, in its words", async () => {
    const { send } = await open();
    expect(await send({ type: "set", label: "Speed", value: 2 })).toEqual({ type: "ack", of: "set" });
    expect(await send({ type: "set", label: "Hand", value: [0.1, 0.2, 1.3] })).toEqual({ type: "ack", of: "set" });
    expect(await send({ type: "set", label: "Hand.z", value: 1.1 })).toEqual({ type: "ack", of: "set" });
    expect(await send({ type: "set", label: "Goal", value: [1, 2] })).toEqual({ type: "ack", of: "set" });
    expect(await send({ type: "release", label: "Hand" })).toEqual({ type: "ack", of: "release" });
    expect(await send({ type: "release" })).toEqual({ type: "ack", of: "release" });
    expect(await send({ type: "push", force: [400, 0, 0] })).toEqual({ type: "ack", of: "push" });
    for (const t of ["pause", "resume", "reset"]) expect(await send({ type: t })).toEqual({ type: "ack", of: t });
    const refused: [unknown, RegExp][] = [
      ["{not json", /^message is not JSON$/],
      ["[1]", /JSON object with a "type"/],
      [{ type: "jump" }, /^type: must be one of set, release, pause, resume, reset, push \(got "jump"\)$/],
      [{ type: "set", label: "Nope", value: 1 }, /^label: "Nope" is not a real-time item of this run \(its real-time labels: Speed, Hand, Goal\)$/],
      [{ type: "set", label: "Speed", value: [1, 2] }, /Speed is a scalar: give one number/],
      [{ type: "set", label: "Hand", value: 1 }, /Hand is a position: give \[x, y, z\]/],
      [{ type: "set", label: "Hand", value: [1, 2] }, /Hand is not horizontal_only/],
      [{ type: "set", label: "Hand.x", value: [1, 2] }, /Hand.x is one coordinate/],
      [{ type: "set", label: "Speed", value: 1e7 }, /^value: /],
      [{ type: "set", label: "Speed", value: "fast" }, /^value: /],
      [{ type: "set", label: "Speed", value: 1, extra: 1 }, /^extra: Extra inputs are not permitted$/],
      [{ type: "release", label: "Nope" }, /^label: not a real-time item of this run/],
      [{ type: "push", force: [6000, 0, 0] }, /^force: /],
      [{ type: "push", force: [1, 0] }, /^force: /],
    ];
    for (const [msg, want] of refused) {
      const got = await send(msg);
      expect(got.type, JSON.stringify(msg)).toBe("error");
      expect(got.error).toMatch(want);
    }
  });

  it("applies commands at the next control step, as the server queues them", async () => {
    const { s, engine, send, frames } = await open();
    await send({ type: "set", label: "Speed", value: 2.5 });
    expect(engine.targets.at(-1)).toEqual([1, 0.5, 0.5, 1.5, 0, 0, 0]); // not yet
    await s.step(1);
    await flush();
    expect(engine.targets.at(-1)![0]).toBe(2.5);
    const f = frames().at(-1);
    expect(f.held).toEqual(["Speed"]);
    expect(f.targets.Speed).toBe(2.5);
    expect(f.values.Speed).toBe(2.75); // the fake's value: target + 0.25
    expect(f.step).toBe(1);
    expect(f.t).toBe(0.025);
  });

  it("holds a position's coordinates, one coordinate, or a horizontal target's x and y", async () => {
    const { s, send, frames } = await open();
    await send({ type: "set", label: "Hand", value: [0.1, 0.2, 1.3] });
    await send({ type: "set", label: "Hand.z", value: 1.7 });
    await send({ type: "set", label: "Goal", value: [3, -2] });
    await s.step(1);
    await flush();
    let f = frames().at(-1);
    expect(f.targets.Hand).toEqual([0.1, 0.2, 1.7]);
    expect(f.targets.Goal).toEqual([3, -2, 0]);
    expect(f.held).toEqual(["Goal.x", "Goal.y", "Hand.x", "Hand.y", "Hand.z"]);
    await send({ type: "release", label: "Hand" });
    await s.step(1);
    await flush();
    f = frames().at(-1);
    expect(f.held).toEqual(["Goal.x", "Goal.y"]);
    expect(f.targets.Hand).toEqual([0.5, 0.5, 1.5]);
    await send({ type: "release" });
    await s.step(1);
    await flush();
    expect(frames().at(-1).held).toEqual([]);
  });

  it("reports per step the state it started from, the observation there and the action", async () => {
    const { s } = await open();
    const rs = await s.step(3);
    expect(rs.map((r) => r.obs[0])).toEqual([0, 1, 2]); // evaluated before each advance
    expect(rs.map((r) => r.actions[0])).toEqual([0, 10, 20]);
    expect(rs.map((r) => r.qpos[0])).toEqual([0, 1, 2]);
  });

  it("evaluates a test hook's hold and state at once", async () => {
    const { s, engine } = await open();
    await s.hold("Hand", [0.2, 0.3, 1.4]);
    expect(engine.targets.at(-1)!.slice(1, 4).map((v) => +v.toFixed(5))).toEqual([0.2, 0.3, 1.4]);
    await s.setState([7, 8], [0, 0]);
    expect(engine.resets.at(-1)).toEqual([7, 8]);
    const [r] = await s.step(1);
    expect(r.obs.slice(2, 5).map((v) => +v.toFixed(5))).toEqual([0.2, 0.3, 1.4]);
  });

  it("pushes the root body for impulse_s, then lets go", async () => {
    const { s, engine, send } = await open();
    await send({ type: "push", force: [400, 0, 0] });
    await s.step(1);
    expect(engine.forces).toEqual([[1, [400, 0, 0]]]);
    await s.step(3); // 0.1 s = 4 control steps of 0.025 s in all
    expect(engine.forces).toEqual([[1, [400, 0, 0]], [1, [0, 0, 0]]]);
    await s.step(2);
    expect(engine.forces.length).toBe(2);
  });

  it("ends an episode on a fall and at max_seconds, and starts the next from init", async () => {
    const { s, engine, frames } = await open();
    engine.fallAt.add(3); // the evaluation after the second step
    await s.step(2);
    await flush();
    let f = frames().at(-1);
    expect(f.events).toEqual([{ episode_end: "fell", after_s: 0.05 }]);
    expect(f).toMatchObject({ episodes: 1, falls: 1, t: 0 });
    expect(f.values.Speed).toBe(1.25); // the fallen state's, as the server shows
    expect(engine.resets.length).toBe(2);
    await s.step(10); // max_seconds 0.25: 10 control steps
    await flush();
    f = frames().at(-1);
    expect(f.events).toEqual([{ episode_end: "time limit", after_s: 0.25 }]);
    expect(f).toMatchObject({ episodes: 2, falls: 1 });
    engine.divergeAt.add(engine.stepped + 1);
    await s.step(1);
    await flush();
    expect(frames().at(-1).events).toEqual([{ episode_end: "diverged", after_s: 0.025 }]);
    expect(frames().at(-1).values.Speed).toBe(null);
  });

  it("resets on command, keeping held targets, and ends a push", async () => {
    const { s, engine, send, frames } = await open();
    await send({ type: "set", label: "Speed", value: 2 });
    await send({ type: "push", force: [0, 300, 0] });
    await s.step(2);
    await send({ type: "reset" });
    await s.step(1);
    await flush();
    const f = frames().at(-1);
    expect(f.t).toBe(0.025);
    expect(f.held).toEqual(["Speed"]);
    expect(engine.resets.length).toBe(2);
    await s.step(5);
    expect(engine.forces).toEqual([[1, [0, 300, 0]]]); // the reset cleared it: no release needed
  });

  it("refuses a flood of commands waiting for the next step", async () => {
    const { s, send } = await open();
    for (let i = 0; i < MAX_PENDING; i++) s.send(JSON.stringify({ type: "pause" }));
    const got = await send({ type: "pause" });
    expect(got).toEqual({ type: "error", error: `too many commands waiting (${MAX_PENDING}): wait for the next frame` });
  });

  it("steps at real time: the steps wall time asks for, a few at a time, none while paused", async () => {
    const clock = new FakeClock();
    const { s, engine, send, frames } = await open({ manual: false, clock });
    clock.t = 1000;
    let wait = await s.tick(); // the first tick: one step now
    expect(engine.stepped).toBe(1);
    expect(wait).toBeCloseTo(25, 6);
    clock.t += 25;
    await s.tick();
    expect(engine.stepped).toBe(2);
    clock.t += 100; // 4 steps late
    await s.tick();
    expect(engine.stepped).toBe(6);
    clock.t += 10 * 25; // 10 due: MAX_CATCHUP now, the rest skipped
    wait = await s.tick();
    expect(engine.stepped).toBe(6 + MAX_CATCHUP);
    expect(wait).toBeGreaterThan(0);
    clock.t += 2000; // far behind: start over
    await s.tick();
    expect(engine.stepped).toBe(7 + MAX_CATCHUP);
    await send({ type: "pause" });
    clock.t += 25;
    await s.tick(); // applies the pause at its step
    const n = engine.stepped;
    clock.t += 1000;
    expect(await s.tick()).toBe(100);
    expect(engine.stepped).toBe(n);
    await flush();
    expect(frames().at(-1).paused).toBe(true);
    await send({ type: "resume" });
    await s.tick(); // the resume is applied, the clock restarted
    clock.t += 25;
    await s.tick();
    expect(engine.stepped).toBeGreaterThan(n);
    s.close();
  });

  it("closes as a socket does", async () => {
    const { s, got } = await open();
    let closed: unknown = null;
    s.onclose = (ev) => (closed = ev);
    s.close(1000, "bye");
    await flush();
    expect(s.readyState).toBe(3);
    expect(closed).toEqual({ code: 1000, reason: "bye", wasClean: true });
    got.length = 0;
    s.send(JSON.stringify({ type: "pause" }));
    await flush();
    expect(got).toEqual([]);
  });
});

describe("parseCommand", () => {
  it("keeps what the server's models keep", () => {
    expect(parseCommand('{"type": "release", "label": null}')).toEqual({ type: "release" });
    expect(parseCommand('{"type": "set", "label": "A", "value": [1, 2, 3]}')).toEqual({ type: "set", label: "A", value: [1, 2, 3] });
  });
});

describe("Rate", () => {
  it("is the count per second over its window", () => {
    const r = new Rate(2000);
    expect(r.value(0)).toBe(0);
    r.add(0, 0);
    r.add(1000, 0.5);
    r.add(2000, 1.0);
    expect(r.value(2000)).toBeCloseTo(0.5);
    r.add(4000, 3.0); // the samples at 0 and 1000 leave the window
    expect(r.value(4000)).toBeCloseTo((3.0 - 1.0) / 2);
    expect(r.value(9000)).toBe(0); // nothing lately
  });
});

describe("checkManifest", () => {
  it("refuses what the page cannot run, naming the field", () => {
    const bad = (patch: Record<string, unknown>) => () => checkManifest({ ...MANIFEST, ...patch });
    expect(bad({ format: "x" })).toThrow(/format must be "anima-web"/);
    expect(bad({ format_version: 2 })).toThrow(/format_version 2 is not the one this page reads \(1\)/);
    expect(bad({ init: { qpos: [0], qvel: [0, 0] } })).toThrow(/init.qpos must be 2 numbers/);
    expect(bad({ channel_defaults: [1] })).toThrow(/channel_defaults must be one number per channel/);
    expect(bad({ follow_body: "tail" })).toThrow(/follow_body must be one of body_ids/);
    expect(bad({ body_ids: { pelvis: 1, head: 9 } })).toThrow(/body_ids.head must be a body id below 3/);
  });
});
