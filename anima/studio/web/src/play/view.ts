// The Play view: pick a trained run, stream its live simulation over /ws/play/{run},
// draw it (three.js, from the hello's geoms) and steer it: a slider per real-time
// scalar and per coordinate of a 3D target, a sphere dragged with the mouse, a click on
// the ground for a horizontal target, push / pause / reset, the status line.
//
// For tests (no pixel reading needed): window.__anima_play = {lastFrame, hello, fps,
// frames, targets, errors, state, run, sent, view, since(step) (recent frames less
// bodies), screenOf([x, y, z]) (client pixels),
// groundAt(clientX, clientY) (the ground point there), follow(on)}
// and data-testid attributes on every control and readout.

import type { Api } from "../api";
import { h } from "../dom";
import { PlayClient, type SocketFactory, playUrl, pushForce } from "./client";
import {
  type Frame,
  type Hello,
  type Item,
  type Vec3,
  type Axis,
  channelsOf,
  component,
  fmt,
  fmtVec,
  sliderStep,
} from "./protocol";
import { SliderModel } from "./rows";
import { PlayScene } from "./scene";
import "./play.css";

interface RunInfo {
  name: string;
  status: string;
  step: number | null;
  has_checkpoint: boolean;
}

interface Row {
  item: Item;
  channel: string;
  axis?: Axis;
  model: SliderModel;
  input: HTMLInputElement;
  target: HTMLElement;
  value: HTMLElement;
  row: HTMLElement;
}

interface ItemPanel {
  item: Item;
  el: HTMLElement;
  target?: HTMLElement; // a position's vector readouts
  value?: HTMLElement;
}

/** The exported page (src/export) plays one run over a socket of its own. */
export interface PlayViewOptions {
  /** Play this run only: no list of runs (and no API calls). */
  run?: string;
  /** Opens the play socket (default: a WebSocket to /ws/play/{run} on the page's host). */
  socket?: SocketFactory;
}

function setText(el: HTMLElement, text: string): void {
  if (el.textContent !== text) el.textContent = text;
}

export class PlayView {
  client: PlayClient | null = null;
  scene: PlayScene | null = null;
  run: string | null = null;
  private rows: Row[] = [];
  private panels: ItemPanel[] = [];
  private dragging: string | null = null;
  private groundLabel: string | null = null;
  private statusTimer: ReturnType<typeof setInterval>;
  // DOM
  private runSelect: HTMLSelectElement;
  private status: HTMLElement;
  private reconnect: HTMLButtonElement;
  private stage: HTMLElement;
  private overlay: HTMLElement;
  private itemsBox: HTMLElement;
  private errorBox: HTMLElement;
  private eventsBox: HTMLElement;
  private pauseBtn: HTMLButtonElement;
  private follow: HTMLInputElement;
  private pushDir: HTMLSelectElement;
  private pushN: HTMLInputElement;
  private groundSelect: HTMLSelectElement;
  private readouts: Record<string, HTMLElement> = {};
  /** The last frames (about 10 s), without their body poses: for tests and debugging. */
  history: Omit<Frame, "bodies">[] = [];

  constructor(private el: HTMLElement, private api: Api | null, private opts: PlayViewOptions = {}) {
    el.classList.add("play");
    this.runSelect = h("select", { "data-testid": "play-run", onchange: () => this.pick() });
    this.status = h("span", { class: "play-conn", "data-testid": "play-status" }, "no run");
    this.reconnect = h("button", { "data-testid": "play-reconnect", onclick: () => this.run && this.connect(this.run) }, "Reconnect");
    this.reconnect.hidden = true;
    const refresh = h("button", { "data-testid": "play-refresh", title: "reload the list of runs", onclick: () => void this.loadRuns() }, "↻");
    this.follow = h("input", { type: "checkbox", "data-testid": "play-follow", checked: true, onchange: () => this.scene?.follow(this.follow.checked) });
    const bar = h("div", { class: "play-bar" },
      h("label", {}, "Run ", this.runSelect), refresh, this.status, this.reconnect,
      h("label", { class: "play-follow" }, this.follow, " camera follows"));

    this.stage = h("div", { class: "play-stage", "data-testid": "play-canvas" });
    this.overlay = h("div", { class: "play-overlay" }, "Pick a trained run.");
    this.stage.appendChild(this.overlay);

    this.pauseBtn = h("button", { "data-testid": "play-pause", disabled: true, onclick: () => this.togglePause() }, "Pause");
    const resetBtn = h("button", { "data-testid": "play-reset", onclick: () => this.client?.reset() }, "Reset");
    this.pushDir = h("select", { "data-testid": "play-push-dir" },
      ...["left", "right", "forward", "back"].map((d) => h("option", { value: d }, d)));
    this.pushN = h("input", { type: "number", "data-testid": "play-push-force", value: 400, min: 0, max: 5000, step: 50 });
    this.pushN.style.width = "5em";
    const pushBtn = h("button", { "data-testid": "play-push", onclick: () => this.push() }, "Push");
    const releaseAll = h("button", { "data-testid": "play-release-all", onclick: () => this.releaseAll() }, "Release all");
    this.groundSelect = h("select", { "data-testid": "play-ground-target", onchange: () => (this.groundLabel = this.groundSelect.value || null) });
    this.groundSelect.hidden = true;

    const stat = (id: string, title: string) => {
      const v = h("span", { "data-testid": id }, "–");
      this.readouts[id] = v;
      return h("span", { class: "play-stat", title }, v);
    };
    const stats = h("div", { class: "play-stats", "data-testid": "play-statusline" },
      "t ", stat("play-time", "seconds into the episode"), " s · episodes ", stat("play-episodes", "episodes ended"),
      " · falls ", stat("play-falls", "episodes ended by a fall"), " · ", stat("play-fps", "frames per second received"), " fps",
      " · policy step ", stat("play-policy-step", "the checkpoint's training step"));

    this.itemsBox = h("div", { class: "play-items", "data-testid": "play-items" });
    this.errorBox = h("div", { class: "play-error", "data-testid": "play-error" });
    this.eventsBox = h("div", { class: "play-events", "data-testid": "play-events" });
    const side = h("aside", { class: "play-side" },
      h("div", { class: "play-buttons" }, this.pauseBtn, resetBtn, releaseAll),
      h("div", { class: "play-buttons" }, pushBtn, this.pushDir, this.pushN, " N"),
      stats, this.groundSelect, this.itemsBox, this.errorBox, this.eventsBox);
    el.append(bar, h("div", { class: "play-main" }, this.stage, side));

    this.statusTimer = setInterval(() => this.tickStatus(), 250);
    window.addEventListener("anima-tab", this.onTab);
    window.addEventListener("anima-play-run", this.onPlayRun);
    this.expose();
    if (opts.run) {
      bar.firstElementChild?.remove(); // the run picker
      refresh.remove();
      this.connect(opts.run);
    } else void this.loadRuns();
  }

  private onTab = (e: Event) => {
    if ((e as CustomEvent).detail === "play") {
      if (!this.opts.run) void this.loadRuns();
      this.scene?.view.fit();
    }
  };

  /** Another view asks to play a run: window.dispatchEvent(new CustomEvent("anima-play-run", {detail: name})). */
  private onPlayRun = (e: Event) => {
    const name = String((e as CustomEvent).detail ?? "");
    if (name) void this.loadRuns(name);
  };

  private expose(): void {
    const self = this;
    (window as unknown as { __anima_play: unknown }).__anima_play = {
      get lastFrame() { return self.client?.lastFrame ?? null; },
      get hello() { return self.client?.hello ?? null; },
      get fps() { return self.client?.rate() ?? 0; },
      get frames() { return self.client?.frames ?? 0; },
      get targets() { return { ...(self.client?.targets ?? {}) }; },
      get errors() { return [...(self.client?.errors ?? [])]; },
      get state() { return self.client?.state ?? "none"; },
      get run() { return self.run; },
      get sent() { return self.client?.sent ?? 0; },
      get view() { return self; },
      /** Frames (less bodies) with a step after ``step`` (of the current connection). */
      since: (step: number) => self.history.filter((f) => f.step > step),
      screenOf: (p: Vec3) => self.scene?.screenOf(p) ?? null,
      groundAt: (x: number, y: number) => self.scene?.groundAt(x, y) ?? null,
      follow: (on: boolean) => {
        self.follow.checked = on;
        self.scene?.follow(on);
      },
    };
  }

  // -- runs -------------------------------------------------------------------------

  async loadRuns(want?: string): Promise<void> {
    if (!this.api) return;
    let runs: RunInfo[];
    try {
      runs = await this.api.get<RunInfo[]>("/api/runs");
    } catch (err) {
      this.showError(`runs: ${(err as Error).message}`);
      return;
    }
    const playable = runs.filter((r) => r.has_checkpoint);
    const keep = want ?? this.runSelect.value ?? "";
    this.runSelect.replaceChildren(
      h("option", { value: "" }, playable.length ? "— pick a run —" : "— no trained run yet —"),
      ...playable.map((r) =>
        h("option", { value: r.name }, `${r.name}${r.status === "running" ? " (training)" : ""}${r.step ? ` · ${r.step.toLocaleString()} steps` : ""}`)),
    );
    if (keep && playable.some((r) => r.name === keep)) this.runSelect.value = keep;
    const live = this.client !== null && this.client.state !== "closed";
    if (want && this.runSelect.value === want && (want !== this.run || !live)) this.connect(want);
    if (!playable.length && !this.client) setText(this.overlay, "No trained run yet: start one in the Training tab.");
  }

  private pick(): void {
    const name = this.runSelect.value;
    if (name) this.connect(name);
    else {
      this.disconnect();
      this.run = null;
    }
  }

  // -- connection -------------------------------------------------------------------

  connect(run: string): void {
    this.disconnect();
    this.run = run;
    this.reconnect.hidden = true;
    setText(this.status, `connecting to ${run}…`);
    this.status.className = "play-conn";
    setText(this.overlay, `Loading ${run}…`);
    this.overlay.hidden = false;
    const mine = () => this.client === client; // a replaced connection's late messages are dropped
    const client: PlayClient = new PlayClient(playUrl(location, run), {
      open: () => mine() && setText(this.status, `connected to ${run}`),
      hello: (hello) => mine() && this.build(hello),
      frame: (f) => mine() && this.onFrame(f),
      error: (m) => mine() && this.showError(m),
      close: (c) => {
        if (!mine()) return;
        setText(this.status, `connection closed (${c.code}${c.reason ? `: ${c.reason}` : ""})`);
        this.status.className = "play-conn closed";
        this.reconnect.hidden = false;
        this.pauseBtn.disabled = true;
      },
    }, { factory: this.opts.socket });
    this.client = client;
  }

  disconnect(): void {
    this.client?.close();
    this.client = null;
    this.scene?.dispose();
    this.scene = null;
    this.rows = [];
    this.panels = [];
    this.itemsBox.replaceChildren();
    this.dragging = null;
    setText(this.errorBox, "");
    this.eventsBox.replaceChildren();
    this.history = [];
    setText(this.status, "no run");
    this.overlay.hidden = false;
    setText(this.overlay, "Pick a trained run.");
  }

  private showError(message: string): void {
    const line = h("div", { class: "play-error-line" }, message);
    this.errorBox.prepend(line);
    while (this.errorBox.childElementCount > 4) this.errorBox.lastElementChild?.remove();
  }

  // -- the model and the controls ---------------------------------------------------

  private build(hello: Hello): void {
    this.scene?.dispose();
    this.scene = null;
    try {
      this.scene = new PlayScene(this.stage, hello, {
        drag: (label, pos, done) => {
          this.dragging = done ? null : label;
          if (done) this.client?.setNow(label, pos);
          else this.client?.set(label, pos);
        },
        ground: (x, y) => this.groundClick(x, y),
      });
      this.scene.follow(this.follow.checked);
      this.overlay.hidden = true;
    } catch (err) {
      setText(this.overlay, `The 3D view cannot start here: ${(err as Error).message}`);
    }
    setText(this.readouts["play-policy-step"], hello.step.toLocaleString());
    this.pauseBtn.disabled = false;
    const horizontal = hello.items.filter((i) => i.kind === "position" && i.horizontal_only);
    this.groundLabel = horizontal[0]?.label ?? null;
    this.groundSelect.replaceChildren(...horizontal.map((i) => h("option", { value: i.label }, `ground click moves ${i.label}`)));
    this.groundSelect.hidden = horizontal.length < 2;
    this.buildItems(hello);
  }

  private buildItems(hello: Hello): void {
    this.rows = [];
    this.panels = [];
    this.itemsBox.replaceChildren();
    if (!hello.items.length) {
      this.itemsBox.appendChild(h("p", { class: "play-note" }, "This run has no real-time items to steer."));
      return;
    }
    for (const item of hello.items) {
      const release = h("button", { class: "play-release", "data-testid": `release-${item.label}`, title: "let the target follow its generation again", onclick: () => this.release(item) }, "release");
      const head = h("div", { class: "play-item-head" }, h("b", {}, item.label),
        h("span", { class: "play-kind" }, item.kind === "scalar" ? "scalar" : item.horizontal_only ? "horizontal: click the ground" : "3D: drag the sphere"), release);
      const panel: ItemPanel = { item, el: h("div", { class: "play-item", "data-testid": `item-${item.label}` }, head) };
      if (item.kind === "position") {
        panel.target = h("span", { "data-testid": `target-${item.label}` }, "–");
        panel.value = h("span", { "data-testid": `value-${item.label}` }, "–");
        panel.el.appendChild(h("div", { class: "play-vec" }, "target ", panel.target, " · now ", panel.value));
      }
      panel.el.appendChild(h("div", { class: "play-row play-row-head" }, h("span"), h("span"),
        h("span", { class: "play-num" }, "target"), h("span", { class: "play-num" }, "now")));
      for (const ch of channelsOf(item)) {
        const model = new SliderModel(ch.min, ch.max, sliderStep(ch.min, ch.max));
        const input = h("input", { type: "range", "data-testid": `slider-${ch.channel}`, "aria-label": `${ch.channel} target`,
          min: model.lo, max: model.hi, step: sliderStep(ch.min, ch.max) });
        input.value = String((model.lo + model.hi) / 2);
        const target = h("span", { class: "play-num", "data-testid": `target-${ch.channel}`, title: "target" }, "–");
        const value = h("span", { class: "play-num play-measured", "data-testid": `value-${ch.channel}`, title: "measured" }, "–");
        const row = h("div", { class: "play-row" }, h("span", { class: "play-ch" }, ch.axis ?? ""), input, target, value);
        const r: Row = { item, channel: ch.channel, axis: ch.axis, model, input, target, value, row };
        input.addEventListener("input", () => this.slid(r, false));
        input.addEventListener("change", () => this.slid(r, true));
        input.addEventListener("pointerdown", () => model.touch(performance.now()));
        this.rows.push(r);
        panel.el.appendChild(row);
      }
      this.panels.push(panel);
      this.itemsBox.appendChild(panel.el);
    }
  }

  private slid(r: Row, done: boolean): void {
    const v = Number(r.input.value);
    r.model.touch(performance.now());
    setText(r.target, fmt(v));
    if (done) this.client?.setNow(r.channel, v);
    else this.client?.set(r.channel, v);
  }

  private release(item: Item): void {
    this.client?.release(item.label);
    for (const r of this.rows) if (r.item === item) r.model.touch(-Infinity);
  }

  private releaseAll(): void {
    this.client?.release();
  }

  private groundClick(x: number, y: number): void {
    const label = this.groundLabel;
    if (!label || !this.client) return;
    this.client.setNow(label, [x, y]);
    this.scene?.placeTarget(label, [x, y, 0]);
  }

  private togglePause(): void {
    const f = this.client?.lastFrame;
    if (f?.paused) this.client?.resume();
    else this.client?.pause();
  }

  private push(): void {
    const max = this.client?.hello?.push.max_force ?? 5000;
    const n = Math.min(Math.max(Number(this.pushN.value) || 0, 0), max);
    this.client?.push(pushForce(this.pushDir.value, n));
  }

  // -- frames -----------------------------------------------------------------------

  private onFrame(f: Frame): void {
    this.scene?.update(f);
    const { bodies: _, ...rest } = f;
    this.history.push(rest);
    if (this.history.length > 400) this.history.splice(0, this.history.length - 400);
    const now = performance.now();
    const held = new Set(f.held);
    for (const r of this.rows) {
      const t = component(f.targets[r.item.label], r.axis);
      const v = component(f.values[r.item.label], r.axis);
      if (r.model.include(t) || r.model.include(v)) {
        r.input.min = String(r.model.lo);
        r.input.max = String(r.model.hi);
      }
      const dragged = this.dragging === r.item.label;
      if (t !== null && r.model.follows(now, dragged)) {
        r.input.value = String(t);
        setText(r.target, fmt(t));
      }
      setText(r.value, fmt(v));
      r.row.classList.toggle("held", held.has(r.channel));
    }
    for (const p of this.panels) {
      if (p.target) setText(p.target, fmtVec(f.targets[p.item.label]));
      if (p.value) setText(p.value, fmtVec(f.values[p.item.label]));
      const anyHeld = f.held.some((c) => c === p.item.label || c.startsWith(`${p.item.label}.`));
      p.el.classList.toggle("held", anyHeld);
    }
    setText(this.readouts["play-time"], f.t.toFixed(2));
    setText(this.readouts["play-episodes"], String(f.episodes));
    setText(this.readouts["play-falls"], String(f.falls));
    setText(this.pauseBtn, f.paused ? "Resume" : "Pause");
    for (const e of f.events) {
      this.eventsBox.prepend(h("div", {}, `episode ${f.episodes}: ${e.episode_end} after ${e.after_s.toFixed(2)} s`));
      while (this.eventsBox.childElementCount > 5) this.eventsBox.lastElementChild?.remove();
    }
  }

  private tickStatus(): void {
    if (!this.client) {
      setText(this.readouts["play-fps"], "–");
      return;
    }
    setText(this.readouts["play-fps"], this.client.rate().toFixed(1));
  }

  dispose(): void {
    clearInterval(this.statusTimer);
    window.removeEventListener("anima-tab", this.onTab);
    window.removeEventListener("anima-play-run", this.onPlayRun);
    this.disconnect();
  }
}

export function mountPlay(el: HTMLElement, api: Api): PlayView {
  return new PlayView(el, api);
}
