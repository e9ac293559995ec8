// The page and its worker (worker.ts: the engine and the play session run there, so that
// drawing never holds the physics back): the messages between them, and the page's side,
// a SocketLike over the worker (the Play view's client talks to it as to the studio's
// socket) and calls of the test hooks.

import type { SocketLike } from "../play/client";
import type { Manifest } from "./manifest";
import type { StepRecord } from "./session";

/** Worker statistics, sent every STATS_MS. */
export interface Stats {
  /** Simulated seconds per wall-clock second (over the last 2 s). */
  simSpeed: number;
  steps: number;
}

export const STATS_MS = 250;

export type Call =
  | { method: "step"; args: [number] }
  | { method: "setState"; args: [number[], number[]] }
  | { method: "hold"; args: [string, number | number[]] };

/** Page -> worker. */
export type ToWorker =
  | { kind: "load"; base: string; manual: boolean }
  | { kind: "open" } // a new play session (the previous one closes)
  | { kind: "send"; data: string } // a client message
  | { kind: "close" }
  | ({ kind: "call"; id: number } & Call);

/** Worker -> page. */
export type FromWorker =
  | { kind: "progress"; what: string }
  | { kind: "loaded"; manifest: Manifest; mujoco: string; ort: string }
  | { kind: "failed"; error: string }
  | { kind: "message"; data: string } // a server message (hello, frame, ack, error)
  | { kind: "ready" } // the session's first frame is out
  | { kind: "stats"; stats: Stats }
  | { kind: "reply"; id: number; result?: unknown; error?: string };

export interface WorkerLike {
  postMessage(msg: ToWorker): void;
  onmessage: ((ev: { data: FromWorker }) => void) | null;
}

/** The page's end of the worker: a socket per play session, the hook's calls, the stats. */
export class WorkerBridge {
  stats: Stats = { simSpeed: 0, steps: 0 };
  private socket: WorkerSocket | null = null;
  private calls = new Map<number, { resolve: (v: unknown) => void; reject: (e: Error) => void }>();
  private nextId = 1;
  private readyWaiters: (() => void)[] = [];
  private isReady = false;

  constructor(private readonly worker: WorkerLike, private readonly handlers: {
    progress?(what: string): void;
    loaded?(manifest: Manifest, versions: { mujoco: string; ort: string }): void;
    failed?(error: string): void;
  } = {}) {
    worker.onmessage = (ev) => this.receive(ev.data);
  }

  load(base: string, manual: boolean): void {
    this.worker.postMessage({ kind: "load", base, manual });
  }

  private receive(msg: FromWorker): void {
    switch (msg.kind) {
      case "progress":
        this.handlers.progress?.(msg.what);
        break;
      case "loaded":
        this.handlers.loaded?.(msg.manifest, { mujoco: msg.mujoco, ort: msg.ort });
        break;
      case "failed":
        this.handlers.failed?.(msg.error);
        break;
      case "message":
        this.socket?.deliver(msg.data);
        break;
      case "ready":
        this.isReady = true;
        for (const w of this.readyWaiters.splice(0)) w();
        break;
      case "stats":
        this.stats = msg.stats;
        break;
      case "reply": {
        const c = this.calls.get(msg.id);
        this.calls.delete(msg.id);
        if (!c) break;
        if (msg.error !== undefined) c.reject(new Error(msg.error));
        else c.resolve(msg.result);
        break;
      }
    }
  }

  /** A new play session in the worker, as a socket (the Play view's SocketFactory). */
  open(): SocketLike {
    this.socket?.ended();
    this.isReady = false;
    const s = new WorkerSocket((m) => this.worker.postMessage(m), () => {
      if (this.socket === s) this.socket = null;
    });
    this.socket = s;
    this.worker.postMessage({ kind: "open" });
    return s;
  }

  /** Resolves once the current session's first frame is out. */
  ready(): Promise<void> {
    return this.isReady ? Promise.resolve() : new Promise((res) => this.readyWaiters.push(res));
  }

  call<T>(c: Call): Promise<T> {
    const id = this.nextId++;
    return new Promise<T>((resolve, reject) => {
      this.calls.set(id, { resolve: resolve as (v: unknown) => void, reject });
      this.worker.postMessage({ kind: "call", id, ...c });
    });
  }

  step(n: number): Promise<StepRecord[]> {
    return this.call({ method: "step", args: [n] });
  }
}

/** One play session in the worker as the Play client's socket. */
export class WorkerSocket implements SocketLike {
  readyState = 1;
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string; wasClean?: boolean }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;

  constructor(private readonly post: (m: ToWorker) => void, private readonly gone: () => void) {
    queueMicrotask(() => this.onopen?.({})); // the client sets its handlers first
  }

  send(data: string): void {
    if (this.readyState === 1) this.post({ kind: "send", data });
  }

  deliver(data: string): void {
    if (this.readyState === 1) this.onmessage?.({ data });
  }

  close(code = 1000, reason = ""): void {
    if (this.readyState !== 1) return;
    this.post({ kind: "close" });
    this.ended(code, reason);
  }

  /** The session is over (closed here, or replaced by a new one). */
  ended(code = 1000, reason = ""): void {
    if (this.readyState !== 1) return;
    this.readyState = 3;
    this.gone();
    queueMicrotask(() => this.onclose?.({ code, reason, wasClean: true }));
  }
}
