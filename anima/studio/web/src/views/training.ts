// Training: start / stop / resume runs (anima train subprocesses), the list of runs,
// live curves from the metrics socket.
import type { Ctx } from "../ctx";
import { ApiError } from "../api";
import { h } from "../dom";
import type { RunInfo } from "../apitypes";
import { type SeriesMap, formatDuration, reduceMetrics } from "../metrics";
import { freeRunName, runStatusText, sourceName } from "../runs";
import { Charts, fmt } from "./charts";

const POLL_MS = 2000;

export function mount(el: HTMLElement, ctx: Ctx): void {
  const { api, store } = ctx;
  const source = h("select", { "data-testid": "train-source" });
  // left empty, the run is named after its spec (the placeholder shows the name)
  const nameInput = h("input", { type: "text", placeholder: "run name", "data-testid": "train-name", size: 16 });
  const stepsInput = h("input", { type: "number", min: 1, step: 1, placeholder: "spec's steps", "data-testid": "train-steps", class: "num wide" });
  const startBtn = h("button", { class: "primary", "data-testid": "train-start" }, "Start training");
  const status = h("div", { class: "status", "data-testid": "train-status" });
  const runsBody = h("tbody");
  const runsTable = h("table", { class: "grid runs", "data-testid": "runs-table" },
    h("thead", {}, h("tr", {}, ...["run", "status", "step", "steps/s", "ETA", "reward", ""].map((t) => h("th", {}, t)))),
    runsBody);
  const chartsTitle = h("h3", { "data-testid": "charts-title" }, "Curves: choose a run");
  const curves = new Charts();
  const charts = curves.el;
  const logBox = h("pre", { class: "log", "data-testid": "run-log" });
  el.append(
    h("div", { class: "toolbar" },
      h("label", {}, "spec ", source), h("label", {}, "run ", nameInput), h("label", {}, "steps ", stepsInput), startBtn),
    status,
    h("div", { class: "train-layout" },
      h("div", { class: "runs-box" }, h("h3", {}, "Runs"), runsTable,
        h("details", {}, h("summary", {}, "trainer output"), logBox)),
      h("div", { class: "charts-box" }, chartsTitle, charts)));

  const say = (text: string, bad = false) => {
    status.textContent = text;
    status.classList.toggle("bad", bad);
  };

  let runNames: string[] = [];
  const defaultName = () => (source.value ? freeRunName(sourceName(source.value), runNames) : "");
  const showDefaultName = () => { nameInput.placeholder = defaultName() || "run name"; };
  source.addEventListener("change", showDefaultName);

  let watched: string | null = null;
  let preferred: string | null = null; // the spec the editor saved last: offered first
  store.onChange((_spec, why) => {
    if (why === "saved" && store.path) preferred = `spec:${store.path}`;
  });
  let socket: WebSocket | null = null;
  let series: SeriesMap = {};

  async function refreshSources(): Promise<void> {
    const [specs, presets] = await Promise.all([
      api.get<{ path: string }[]>("/api/specs"), api.get<{ name: string }[]>("/api/presets")]);
    const keep = source.value;
    source.innerHTML = "";
    const g1 = h("optgroup", { label: "workspace specs" });
    for (const s of specs) g1.append(h("option", { value: `spec:${s.path}` }, s.path));
    const g2 = h("optgroup", { label: "presets (read-only)" });
    for (const p of presets) g2.append(h("option", { value: `preset:${p.name}` }, p.name));
    source.append(g1, g2);
    const has = (v: string) => [...source.options].some((o) => o.value === v);
    const editor = store.path && specs.some((s) => s.path === store.path) ? `spec:${store.path}` : "";
    if (preferred && has(preferred)) source.value = preferred;
    else source.value = keep && has(keep) ? keep : editor || source.options[0]?.value || "";
    preferred = null;
    showDefaultName();
  }

  function watch(name: string | null): void {
    if (socket) { socket.onclose = null; socket.close(); socket = null; }
    watched = name;
    series = {};
    curves.clear();
    charts.dataset.run = name ?? "";
    if (!name) { chartsTitle.textContent = "Curves: choose a run"; return; }
    chartsTitle.textContent = `Curves: ${name}`;
    const ws = new WebSocket(api.wsUrl(`/ws/runs/${encodeURIComponent(name)}/metrics?since=0`));
    socket = ws;
    ws.onmessage = (ev) => {
      let msg: any;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.type === "metrics") {
        series = reduceMetrics(series, msg);
        charts.dataset.rows = String(msg.next ?? "");
        curves.draw(series);
      } else if (msg.type === "status") {
        chartsTitle.textContent = `Curves: ${name} (${msg.status})`;
        charts.dataset.status = msg.status;
      }
    };
    ws.onclose = () => {
      if (socket === ws && watched === name) setTimeout(() => { if (watched === name && socket === ws) watch(name); }, 2000);
    };
    void showLog(name);
  }

  async function showLog(name: string): Promise<void> {
    try {
      const r = await api.get<{ log_tail: string }>(`/api/runs/${encodeURIComponent(name)}`);
      logBox.textContent = r.log_tail;
    } catch { /* a run made elsewhere */ }
  }

  async function action(method: () => Promise<unknown>, done: string): Promise<void> {
    try {
      await method();
      say(done);
    } catch (err) {
      say((err as ApiError).message, true);
    }
    await refreshRuns();
  }

  const rowEls = new Map<string, { tr: HTMLTableRowElement; cells: HTMLElement[]; stop: HTMLButtonElement; resume: HTMLButtonElement; webPage: HTMLButtonElement }>();

  const exporting = new Set<string>();

  /** The run as a static web page (`anima export --web`), downloaded as NAME-web.zip. */
  async function exportWebPage(name: string, button: HTMLButtonElement): Promise<void> {
    exporting.add(name);
    button.disabled = true;
    say(`exporting ${name} as a web page...`);
    try {
      const zip = await api.blob(`/api/runs/${encodeURIComponent(name)}/web-export.zip`);
      const a = h("a", { href: URL.createObjectURL(zip), download: `${name}-web.zip` });
      a.click();
      setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
      say(`exported ${name}-web.zip: unzip it and serve the folder (docs/web-export.md)`);
    } catch (err) {
      say((err as ApiError).message, true);
    } finally {
      exporting.delete(name);
      button.disabled = false;
    }
  }

  function runRow(name: string) {
    let r = rowEls.get(name);
    if (!r) {
      const watchBtn = h("button", { "data-testid": `run-watch-${name}`, onclick: () => { watch(name); void refreshRuns(); } }, "Curves");
      const stop = h("button", {
        "data-testid": `run-stop-${name}`,
        onclick: () => action(() => api.post(`/api/runs/${encodeURIComponent(name)}/stop`), `stopping ${name} (it checkpoints first)`),
      }, "Stop");
      const resume = h("button", {
        "data-testid": `run-resume-${name}`,
        onclick: () => {
          const steps = stepsInput.value.trim() ? Number(stepsInput.value) : undefined;
          return action(() => api.post("/api/runs", { name, resume: true, ...(steps ? { steps } : {}) }), `resumed ${name}`)
            .then(() => watch(name));
        },
      }, "Resume");
      const webPage: HTMLButtonElement = h("button", {
        "data-testid": `run-web-export-${name}`,
        title: "the trained character as a static web page (a zip)",
        onclick: () => exportWebPage(name, webPage),
      }, "Export web page");
      const cells = [0, 1, 2, 3, 4, 5].map(() => h("td"));
      const tr = h("tr", { "data-testid": `run-row-${name}` }, ...cells, h("td", { class: "actions" }, watchBtn, stop, resume, webPage));
      r = { tr, cells, stop, resume, webPage };
      rowEls.set(name, r);
    }
    return r;
  }

  async function refreshRuns(): Promise<void> {
    let runs: RunInfo[];
    try {
      runs = await api.get<RunInfo[]>("/api/runs");
    } catch {
      return;
    }
    runNames = runs.map((r) => r.name);
    showDefaultName();
    const names = new Set(runNames);
    for (const [n, r] of rowEls) if (!names.has(n)) { r.tr.remove(); rowEls.delete(n); }
    for (const r of runs) {
      const el = runRow(r.name);
      const step = r.step === null ? "–" : r.steps_total ? `${r.step.toLocaleString("en-US")} / ${r.steps_total.toLocaleString("en-US")}` : r.step.toLocaleString("en-US");
      const texts = [
        r.name,
        runStatusText(r),
        step,
        r.steps_per_s ? Math.round(r.steps_per_s).toLocaleString("en-US") : "–",
        r.status === "running" ? formatDuration(r.eta_s) : "–",
        fmt(r.reward),
      ];
      texts.forEach((t, i) => { if (el.cells[i].textContent !== t) el.cells[i].textContent = t; });
      el.cells[1].className = `st-${r.status}${r.finished ? " st-finished" : ""}`;
      el.tr.dataset.status = r.status;
      el.tr.dataset.finished = String(r.finished);
      el.tr.classList.toggle("watched", r.name === watched);
      el.stop.disabled = r.status !== "running";
      el.resume.disabled = r.status === "running" || !r.has_checkpoint;
      el.webPage.disabled = !r.has_checkpoint || exporting.has(r.name);
      runsBody.appendChild(el.tr);
    }
    if (watched) void showLog(watched);
  }

  startBtn.addEventListener("click", async () => {
    const [kind, value] = [source.value.slice(0, source.value.indexOf(":")), source.value.slice(source.value.indexOf(":") + 1)];
    if (!value) { say("choose a spec (save one in the Spec tab) or a preset", true); return; }
    const name = nameInput.value.trim() || defaultName();
    const body: Record<string, unknown> = { name, [kind === "preset" ? "preset" : "spec"]: value };
    if (stepsInput.value.trim()) body.steps = Number(stepsInput.value);
    try {
      await api.post("/api/runs", body);
      say(`started ${name}`);
      await refreshRuns();
      watch(name);
    } catch (err) {
      say((err as ApiError).message, true);
    }
  });

  let timer: ReturnType<typeof setInterval> | null = null;
  const visible = () => !el.hidden;
  const tick = () => { if (visible()) void refreshRuns(); };
  window.addEventListener("anima-tab", (ev) => {
    if ((ev as CustomEvent).detail === "training") {
      void refreshSources();
      void refreshRuns();
    }
  });
  timer = setInterval(tick, POLL_MS);
  void timer;
  void refreshSources().catch((err) => say((err as Error).message, true));
  void refreshRuns();
}
