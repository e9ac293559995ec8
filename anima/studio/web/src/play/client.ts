// The play socket's client: connects, parses, keeps the latest state (hello, last frame,
// measured frame rate, the targets this page sent), throttles slider messages, and
// reports errors and the socket's close instead of throwing.

import { FpsMeter } from "./fps";
import {
  type ClientMessage,
  type Frame,
  type Hello,
  type TargetValue,
  type Vec3,
  parseServerMessage,
} from "./protocol";
import { type Clock, KeyedThrottle, realClock } from "./throttle";

/** The part of the browser's WebSocket used here (a fake one in the unit tests). */
export interface SocketLike {
  readonly readyState: number;
  send(data: string): void;
  close(code?: number, reason?: string): void;
  onopen: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
  onclose: ((ev: { code: number; reason: string; wasClean?: boolean }) => void) | null;
  onerror: ((ev: unknown) => void) | null;
}

export type SocketFactory = (url: string) => SocketLike;

const OPEN = 1;

export interface PlayHandlers {
  open?(): void;
  hello?(h: Hello): void;
  frame?(f: Frame): void;
  ack?(of: string): void;
  /** An error message from the server, or one found here (a malformed message). */
  error?(message: string): void;
  close?(info: { code: number; reason: string }): void;
}

export type PlayState = "connecting" | "open" | "closed";

/** The socket's address for ``run`` on the page's own host (ws: or wss: as the page). */
export function playUrl(loc: { protocol: string; host: string }, run: string): string {
  const scheme = loc.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${loc.host}/ws/play/${encodeURIComponent(run)}`;
}

export interface PlayClientOptions {
  factory?: SocketFactory;
  clock?: Clock;
  /** Minimum ms between two "set" messages for one label (default 50: 20/s). */
  throttleMs?: number;
}

export class PlayClient {
  state: PlayState = "connecting";
  hello: Hello | null = null;
  lastFrame: Frame | null = null;
  readonly fps = new FpsMeter(2000);
  frames = 0;
  /** The targets this page asked for, by the label sent ("CoMVelX", "LeftHand.z", ...). */
  targets: Record<string, TargetValue | number[]> = {};
  errors: string[] = [];
  sent = 0;
  private socket: SocketLike;
  private throttle: KeyedThrottle<number | number[]>;
  private clock: Clock;

  constructor(
    readonly url: string,
    private handlers: PlayHandlers = {},
    opts: PlayClientOptions = {},
  ) {
    this.clock = opts.clock ?? realClock;
    const factory = opts.factory ?? ((u: string) => new WebSocket(u) as unknown as SocketLike);
    this.throttle = new KeyedThrottle(
      (label, value) => this.send({ type: "set", label, value }),
      opts.throttleMs ?? 50,
      this.clock,
    );
    this.socket = factory(url);
    this.socket.onopen = () => {
      this.state = "open";
      this.handlers.open?.();
    };
    this.socket.onmessage = (ev) => this.receive(ev.data);
    this.socket.onerror = () => {
      /* the close event follows with the code */
    };
    this.socket.onclose = (ev) => {
      this.state = "closed";
      this.throttle.dispose();
      this.handlers.close?.({ code: ev.code, reason: ev.reason });
    };
  }

  get open(): boolean {
    return this.state === "open" && this.socket.readyState === OPEN;
  }

  /** Measured frames per second (over the last 2 s). */
  rate(): number {
    return this.fps.rate(this.clock.now());
  }

  private receive(data: unknown): void {
    if (typeof data !== "string") {
      this.fail("server sent a binary message");
      return;
    }
    let msg;
    try {
      msg = parseServerMessage(data);
    } catch (err) {
      this.fail((err as Error).message);
      return;
    }
    switch (msg.type) {
      case "hello":
        this.hello = msg;
        this.handlers.hello?.(msg);
        break;
      case "frame":
        this.frames++;
        this.fps.tick(this.clock.now());
        this.lastFrame = msg;
        this.handlers.frame?.(msg);
        break;
      case "ack":
        this.handlers.ack?.(msg.of);
        break;
      case "error":
        this.fail(msg.error);
        break;
    }
  }

  private fail(message: string): void {
    this.errors.push(message);
    if (this.errors.length > 50) this.errors.shift();
    this.handlers.error?.(message);
  }

  /** Send one message now; false (and nothing sent) when the socket is not open. */
  send(msg: ClientMessage): boolean {
    if (!this.open) return false;
    this.socket.send(JSON.stringify(msg));
    this.sent++;
    return true;
  }

  /** Hold a target, throttled per label (slider drags): the latest value always goes out. */
  set(label: string, value: number | number[]): void {
    this.targets[label] = value as TargetValue;
    this.throttle.push(label, value);
  }

  /** Hold a target now (a click, a drop). */
  setNow(label: string, value: number | number[]): boolean {
    this.targets[label] = value as TargetValue;
    this.throttle.cancel(label);
    return this.send({ type: "set", label, value });
  }

  /** Let ``label`` (or every target) follow its generation again. */
  release(label?: string): boolean {
    if (label === undefined) {
      this.throttle.dispose();
      this.targets = {};
      return this.send({ type: "release" });
    }
    for (const k of Object.keys(this.targets)) {
      if (k === label || k.startsWith(`${label}.`)) {
        this.throttle.cancel(k);
        delete this.targets[k];
      }
    }
    return this.send({ type: "release", label });
  }

  pause(): boolean {
    return this.send({ type: "pause" });
  }

  resume(): boolean {
    return this.send({ type: "resume" });
  }

  reset(): boolean {
    return this.send({ type: "reset" });
  }

  push(force: Vec3): boolean {
    return this.send({ type: "push", force });
  }

  close(): void {
    this.throttle.dispose();
    if (this.state !== "closed") this.socket.close(1000, "closed by the page");
  }
}

/** The push's force for a direction name (world: x forward, y left, z up), in newtons. */
export function pushForce(direction: string, newtons: number): Vec3 {
  const dirs: Record<string, Vec3> = {
    forward: [1, 0, 0],
    back: [-1, 0, 0],
    left: [0, 1, 0],
    right: [0, -1, 0],
  };
  const d = dirs[direction] ?? dirs.left;
  return [d[0] * newtons + 0, d[1] * newtons + 0, d[2] * newtons + 0]; // + 0: no -0
}
