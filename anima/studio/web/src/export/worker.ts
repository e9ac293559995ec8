// The exported page's worker: loads the folder (loader.ts), runs the play session
// (session.ts) over the engine (engine.ts) and relays its messages to the page (bridge.ts).
// Off the page's thread, a slow frame drawn (software WebGL) never slows the simulation.

/// <reference lib="webworker" />
import type { FromWorker, ToWorker } from "./bridge";
import { STATS_MS } from "./bridge";
import type { MujocoEngine } from "./engine";
import { load, mujocoVersion } from "./loader";
import type { Manifest } from "./manifest";
import { LocalSession } from "./session";

const scope = self as unknown as DedicatedWorkerGlobalScope;
const post = (m: FromWorker) => scope.postMessage(m);

let engine: MujocoEngine | null = null;
let manifest: Manifest | null = null;
let manual = false;
let session: LocalSession | null = null;
let loading: Promise<void> | null = null;
let wantOpen = false;

function open(): void {
  if (!engine || !manifest) {
    wantOpen = true; // once loaded
    return;
  }
  const previous = session;
  previous?.close();
  const s = new LocalSession(engine, manifest, { manual, after: previous?.idle() });
  s.onmessage = (ev) => {
    if (session === s) post({ kind: "message", data: ev.data as string });
  };
  session = s;
  s.ready().then(() => session === s && post({ kind: "ready" }), () => undefined);
}

async function call(msg: Extract<ToWorker, { kind: "call" }>): Promise<unknown> {
  if (!session) throw new Error("the page is not ready (await window.__anima.ready)");
  await session.ready();
  switch (msg.method) {
    case "step":
      return session.step(msg.args[0]);
    case "setState":
      return session.setState(msg.args[0], msg.args[1]);
    case "hold":
      return session.hold(msg.args[0], msg.args[1]);
  }
}

scope.onmessage = (ev: MessageEvent<ToWorker>) => {
  const msg = ev.data;
  switch (msg.kind) {
    case "load":
      if (loading) return;
      manual = msg.manual;
      loading = load(new URL(msg.base), (what) => post({ kind: "progress", what }))
        .then((loaded) => {
          engine = loaded.engine;
          manifest = loaded.manifest;
          post({ kind: "loaded", manifest, mujoco: mujocoVersion(engine.mj), ort: loaded.ort });
          if (wantOpen) open();
        })
        .catch((err: Error) => post({ kind: "failed", error: err.message }));
      break;
    case "open":
      open();
      break;
    case "send":
      session?.send(msg.data);
      break;
    case "close":
      session?.close();
      break;
    case "call":
      call(msg).then(
        (result) => post({ kind: "reply", id: msg.id, result }),
        (err: Error) => post({ kind: "reply", id: msg.id, error: err.message }),
      );
      break;
  }
};

setInterval(() => {
  if (session) post({ kind: "stats", stats: { simSpeed: session.simRate.value(performance.now()), steps: session.steps } });
}, STATS_MS);
