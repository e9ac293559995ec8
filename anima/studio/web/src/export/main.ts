// The exported page (`anima export RUN --web OUT`, docs/web-export.md): the studio's Play
// view over a LocalSession, the run's simulation and policy running in this page.
//
// ?manual=1: nothing advances on its own; window.__anima.step(n) does (the parity test).
// For tests and the benchmark, window.__anima = {ready (a promise), isReady, error,
// manual, manifest, mujoco (its version here), step(n) -> [{obs, actions, qpos}] (per
// step: the state it started from, the observation there, the action),
// setState(qpos, qvel), hold(label, value), counters() -> {simSpeed (simulated s per wall
// s), stepsPerSecond, fps (frames drawn per s), steps, frames}}; the counters are also shown
// (data-testid export-sim-speed, export-fps).

import "../style.css";
import "./export.css";
import { h } from "../dom";
import { PlayView } from "../play/view";
import { WorkerBridge } from "./bridge";
import type { Manifest } from "./manifest";
import { Rate, type StepRecord } from "./session";

interface Counters {
  simSpeed: number;
  stepsPerSecond: number;
  fps: number;
  steps: number;
  frames: number;
}

interface Hook {
  ready: Promise<void>;
  isReady: boolean;
  error: string | null;
  manual: boolean;
  manifest: Manifest | null;
  mujoco: string;
  step(n?: number): Promise<StepRecord[]>;
  setState(qpos: number[], qvel: number[]): Promise<void>;
  hold(label: string, value: number | number[]): Promise<void>;
  counters(): Counters;
}

function start(root: HTMLElement): void {
  const params = new URLSearchParams(location.search);
  const manual = params.get("manual") === "1";
  const title = h("span", { class: "brand" }, "Anima");
  const speed = h("span", { "data-testid": "export-sim-speed", title: "simulated seconds per wall-clock second" }, "–");
  const fps = h("span", { "data-testid": "export-fps", title: "frames drawn per second" }, "–");
  const stats = h("span", { class: "export-stats" }, "speed ", speed, "× real time · ", fps, " fps");
  const header = h("header", { class: "topbar" }, title, stats);
  const progress = h("div", { class: "export-progress", "data-testid": "export-progress" }, "loading…");
  const playEl = h("section", { class: "view view-play", "data-testid": "view-play" });
  const credits = h("footer", { class: "export-credits", "data-testid": "export-credits" });
  root.replaceChildren(header, h("main", {}, progress, playEl, credits));

  let view: PlayView | null = null;
  const drawn = new Rate();
  let resolveReady!: () => void;
  let rejectReady!: (e: Error) => void;
  const fail = (message: string) => {
    hook.error = message;
    progress.hidden = false;
    progress.textContent = `This page cannot start: ${message}`;
    progress.classList.add("failed");
    console.error(`anima: ${message}`);
    rejectReady(new Error(message));
  };
  const worker = new Worker(new URL("./worker.ts", import.meta.url), { type: "module" });
  worker.onerror = (e) => fail(`its worker failed: ${e.message || "it could not be loaded"}`);
  const bridge = new WorkerBridge(worker as unknown as ConstructorParameters<typeof WorkerBridge>[0], {
    progress: (what) => (progress.textContent = `${what}…`),
    failed: fail,
    loaded: (manifest, { mujoco, ort }) => {
      hook.manifest = manifest;
      hook.mujoco = mujoco;
      const name = (manifest as unknown as { name?: string }).name ?? "policy";
      title.textContent = `Anima · ${name}`;
      document.title = `${name} · Anima`;
      credits.textContent = `Runs in this page: MuJoCo ${mujoco} (WebAssembly) and ONNX Runtime Web ${ort}; ` +
        `trained with MuJoCo ${manifest.mujoco_python} (Python).` + (manual ? " Manual mode: nothing advances on its own." : "");
      view = new PlayView(playEl, null, { run: name, socket: () => bridge.open() });
      progress.hidden = true;
      bridge.ready().then(() => {
        hook.isReady = true;
        resolveReady();
      });
    },
  });
  const ready = () => hook.ready;
  const hook: Hook = {
    ready: new Promise<void>((res, rej) => {
      resolveReady = res;
      rejectReady = rej;
    }),
    isReady: false,
    error: null,
    manual,
    manifest: null,
    mujoco: "",
    step: (n = 1) => ready().then(() => bridge.step(n)),
    setState: (qpos, qvel) => ready().then(() => bridge.call({ method: "setState", args: [qpos, qvel] })),
    hold: (label, value) => ready().then(() => bridge.call({ method: "hold", args: [label, value] })),
    counters: () => {
      const simSpeed = bridge.stats.simSpeed;
      return {
        simSpeed,
        stepsPerSecond: simSpeed / (hook.manifest?.ctrl_dt ?? 1),
        fps: drawn.value(performance.now()),
        steps: bridge.stats.steps,
        frames: framesDrawn(),
      };
    },
  };
  hook.ready.catch(() => undefined); // a failure is shown on the page and in hook.error
  (window as unknown as { __anima: Hook }).__anima = hook;
  function framesDrawn(): number {
    return view?.scene?.view.renderer.info.render.frame ?? 0;
  }
  setInterval(() => {
    drawn.add(performance.now(), framesDrawn());
    const c = hook.counters();
    speed.textContent = hook.isReady ? c.simSpeed.toFixed(2) : "–";
    fps.textContent = hook.isReady ? c.fps.toFixed(0) : "–";
  }, 250);
  bridge.load(new URL(".", location.href).href, manual);
}

start(document.getElementById("app")!);
