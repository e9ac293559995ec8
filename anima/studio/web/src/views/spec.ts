// The spec editor (the seed's Inspector): lists and checkboxes over the spec's YAML
// form, every edit validated by the server (POST /api/check) and the error shown at
// the field whose path the server names.
import type { Ctx } from "../ctx";
import { ApiError, encPath } from "../api";
import { debounce, h, select } from "../dom";
import {
  ERROR_DEFAULTS, GENERATIONS, type RealtimeSection, type SpecForm, applyInitialPose, cleanSpec, clone, contactsOf, fieldForError,
  locksOf, newRealtimeInfo, newRealtimePosition, newReward, parseNumber, rewardRows, setErrorReward,
  setContact, setLock, setSymmetry, symmetryOf,
} from "../specmodel";

interface Label { name: string; kind: "scalar" | "position"; unit: string; description: string }
interface CharacterDesc {
  name: string; bodies: string[]; ground_ok: string[]; limb_pairs: Record<string, { left: string; right: string }>;
  poses: Record<string, Record<string, number>>;
}

const TRAINING_FIELDS: [string, string][] = [
  ["steps", "int"], ["envs", "int"], ["seed", "int"], ["learning_rate", "num"], ["entropy_coef", "num"],
  ["batch_size", "int"], ["buffer_size", "int"], ["epochs", "int"], ["unroll", "int"],
  ["gamma", "num"], ["gae_lambda", "num"], ["clip_epsilon", "num"],
];
const PHYSICS_FIELDS = ["sim_dt", "ctrl_dt", "reset_noise_deg"];

export function mount(el: HTMLElement, ctx: Ctx): void {
  const { api, store } = ctx;
  let labels: Label[] = [];
  let characters: string[] = ["walker"];
  let scenes: Record<string, Record<string, number>> = { flat: {} };
  let presets: string[] = [];
  let specFiles: string[] = [];
  let savedPoses: Record<string, Record<string, number>> = {};
  let desc: CharacterDesc | null = null;
  let checkSeq = 0;
  let lastError: ApiError | null = null;

  // -- the frame --------------------------------------------------------------------
  const specSelect = h("select", { "data-testid": "spec-open-select" });
  const openBtn = h("button", { "data-testid": "spec-open" }, "Open");
  const presetSelect = h("select", { "data-testid": "spec-preset-select" });
  const fromPresetBtn = h("button", { "data-testid": "spec-from-preset" }, "New from preset");
  const newBtn = h("button", { "data-testid": "spec-new" }, "New empty");
  const pathInput = h("input", { type: "text", placeholder: "my-spec.yaml", "data-testid": "spec-path", size: 28 });
  const saveBtn = h("button", { class: "primary", "data-testid": "spec-save" }, "Save");
  const trainBtn = h("button", { "data-testid": "spec-train", title: "train the saved spec", onclick: () => ctx.showTab("training") }, "Train…");
  const status = h("div", { class: "status", "data-testid": "spec-status" }, "…");
  const saveStatus = h("div", { class: "save-status", "data-testid": "spec-save-status" });
  const form = h("div", { class: "spec-form" });
  const yamlBox = h("pre", { class: "yaml", "data-testid": "spec-yaml" });
  el.append(
    h("div", { class: "toolbar" },
      h("span", { class: "group" }, specSelect, openBtn),
      h("span", { class: "group" }, presetSelect, fromPresetBtn, newBtn),
      h("span", { class: "group" }, h("label", {}, "specs/ ", pathInput), saveBtn, trainBtn)),
    status, saveStatus, form,
    h("details", { class: "yaml-box" }, h("summary", {}, "Saved YAML (what the server wrote)"), yamlBox));

  const say = (text: string, ok: boolean) => {
    status.textContent = text;
    status.classList.toggle("ok", ok);
    status.classList.toggle("bad", !ok);
  };

  // -- field helpers ------------------------------------------------------------------

  /** Wrap an input with its error slot (data-path = the spec path the server reports). */
  function field(path: string, input: HTMLElement, label?: string): HTMLElement {
    input.dataset.path = path;
    input.classList.add("input");
    const err = h("span", { class: "field-error", "data-path": path, "data-testid": `error-${path}` });
    err.hidden = true;
    return h("span", { class: "field" }, label ? h("label", { class: "lbl" }, label) : null, input, err);
  }

  /** A number input editing obj[key]; `optional`: empty removes the key (its default). */
  function numInput(path: string, get: () => any, set: (v: any) => void, optional: boolean, attrs: Record<string, any> = {}) {
    const v = get();
    const inp = h("input", { type: "number", step: "any", value: v ?? "", class: "num", ...attrs });
    inp.addEventListener("input", () => {
      const parsed = parseNumber(inp.value);
      if (parsed === null && optional) set(undefined);
      else set(parsed);
      edited();
    });
    return field(path, inp);
  }

  function setKey(obj: any, key: string, v: any) {
    if (v === undefined) delete obj[key];
    else obj[key] = v;
  }

  function section(title: string, path: string, ...body: (Node | null)[]) {
    const err = h("span", { class: "field-error", "data-path": path, "data-testid": `error-${path}` });
    err.hidden = true;
    return h("fieldset", { class: "section", "data-section": path },
      h("legend", {}, title), err, ...body);
  }

  const labelsOf = (kind: string) => labels.filter((l) => l.kind === kind).map((l) => l.name);

  function labelSelect(path: string, kind: string, value: string, onChange: (v: string) => void) {
    const names = labelsOf(kind);
    const opts = names.includes(value) || !value ? names : [value, ...names];
    const s = select(opts, value);
    s.addEventListener("change", () => {
      onChange(s.value);
      edited(true);
    });
    return field(path, s);
  }

  // -- rendering ------------------------------------------------------------------------

  function render(): void {
    const spec = store.spec;
    form.innerHTML = "";
    hints.length = 0;
    form.append(
      renderGeneral(spec),
      renderRealtimeInfo(spec),
      renderRealtimePositions(spec),
      renderRewards(spec),
      h("div", { class: "two-col" }, renderSymmetry(spec), renderLocks(spec)),
      h("div", { class: "two-col" }, renderPhysics(spec), renderTermination(spec)),
      renderTraining(spec));
    if (lastError) showError(lastError);
  }

  function renderGeneral(spec: SpecForm) {
    const charSel = select(characters.includes(spec.character ?? "walker") ? characters
      : [spec.character, ...characters], spec.character ?? "walker");
    charSel.addEventListener("change", () => {
      spec.character = charSel.value;
      void loadCharacter().then(() => edited(true));
    });
    const sceneType = typeof spec.scene === "string" ? spec.scene : (spec.scene?.type ?? "flat");
    const sceneSel = select(Object.keys(scenes).includes(sceneType) ? Object.keys(scenes)
      : [sceneType, ...Object.keys(scenes)], sceneType);
    sceneSel.addEventListener("change", () => {
      if (sceneSel.value === "flat") delete spec.scene;
      else spec.scene = { type: sceneSel.value };
      edited(true);
    });
    const sceneOpts = h("span", { class: "inline-fields" });
    for (const [opt, def] of Object.entries(scenes[sceneType] ?? {})) {
      sceneOpts.append(h("span", { class: "opt" }, h("label", { class: "lbl" }, opt),
        numInput(`scene.${opt}`, () => (typeof spec.scene === "object" ? spec.scene?.[opt] : undefined),
          (v) => {
            if (typeof spec.scene !== "object" || !spec.scene) spec.scene = { type: sceneType };
            setKey(spec.scene, opt, v);
          }, true, { placeholder: String(def) })));
    }
    // initial pose: built-in, saved, or inline angles
    const pose = spec.initial_pose;
    const builtin = Object.keys(desc?.poses ?? { stand: {} });
    const fromSpec = spec.poses && typeof spec.poses === "object" ? Object.keys(spec.poses) : [];
    const opts: [string, string][] = builtin.map((n) => [`builtin:${n}`, `${n} (built-in)`]);
    for (const n of fromSpec) opts.push([`spec:${n}`, `${n} (this spec's poses)`]);
    for (const n of Object.keys(savedPoses)) opts.push([`saved:${n}`, `${n} (saved)`]);
    let current = "builtin:stand";
    if (pose && typeof pose === "object") {
      opts.push(["inline:", "(inline angles)"]);
      current = "inline:";
    } else if (typeof pose === "string") {
      current = fromSpec.includes(pose) ? `spec:${pose}`
        : typeof spec.poses === "string" && savedPoses[pose] ? `saved:${pose}`
          : builtin.includes(pose) ? `builtin:${pose}` : `other:${pose}`;
      if (current.startsWith("other:")) opts.push([current, pose]);
    }
    const poseSel = select(opts, current);
    poseSel.addEventListener("change", () => {
      const [kind, name] = [poseSel.value.slice(0, poseSel.value.indexOf(":")), poseSel.value.slice(poseSel.value.indexOf(":") + 1)];
      if (kind === "builtin") applyInitialPose(spec, { kind: "builtin", name }, pathInput.value);
      else if (kind === "saved") applyInitialPose(spec, { kind: "saved", name, pose: savedPoses[name] }, pathInput.value);
      else if (kind === "spec") spec.initial_pose = name;
      edited(true);
    });
    return section("Character and scene", "character",
      h("div", { class: "row" },
        field("character", charSel, "character"),
        field("scene.type", sceneSel, "scene"), sceneOpts),
      h("div", { class: "row" }, field("initial_pose", poseSel, "initial pose"),
        h("button", { "data-testid": "edit-pose", onclick: () => ctx.showTab("pose") }, "Pose editor…"),
        typeof spec.poses === "string" ? h("span", { class: "hint", "data-path": "poses" },
          `poses: ${spec.poses}`) : null,
        (() => {
          const e = h("span", { class: "field-error", "data-path": "poses", "data-testid": "error-poses" });
          e.hidden = true;
          return e;
        })()));
  }

  function generationFields(path: string, it: any) {
    const gen = select([...GENERATIONS], it.generation ?? "random_at_episode_start");
    const extra = h("span", { class: "inline-fields" });
    const fill = () => {
      extra.innerHTML = "";
      if ((it.generation ?? "random_at_episode_start") === "sweep") {
        extra.append(h("label", { class: "lbl" }, "period_s"),
          numInput(`${path}.period_s`, () => it.period_s, (v) => setKey(it, "period_s", v), true, { placeholder: "10" }));
      } else if (it.generation === "random_during_episode") {
        extra.append(h("label", { class: "lbl" }, "interval_s"),
          numInput(`${path}.interval_s`, () => it.interval_s, (v) => setKey(it, "interval_s", v), true, { placeholder: "2" }));
      }
    };
    gen.addEventListener("change", () => {
      it.generation = gen.value;
      if (gen.value !== "sweep") delete it.period_s;
      if (gen.value !== "random_during_episode") delete it.interval_s;
      fill();
      edited();
    });
    fill();
    return [field(`${path}.generation`, gen), extra];
  }

  const hintText = (it: any) => {
    const e = { ...ERROR_DEFAULTS, ...(it?.error_reward ?? {}) };
    return `→ ${it?.label}Error: tol ${e.tol_min}…${e.tol_max}, priority ${e.priority}`;
  };
  const hints: [HTMLElement, any][] = [];
  function errorHint(it: any) {
    const el = h("span", { class: "hint", title: "edit it in the rewards list (auto)" }, hintText(it));
    hints.push([el, it]);
    return el;
  }

  function removeButton(testid: string, onclick: () => void) {
    return h("button", { class: "remove", title: "remove", "data-testid": testid, onclick: () => { onclick(); edited(true); } }, "✕");
  }

  function renderRealtimeInfo(spec: SpecForm) {
    const items: any[] = spec.realtime_info ?? [];
    const rows = items.map((it, i) => {
      const p = `realtime_info[${i}]`;
      return h("div", { class: "item-row", "data-testid": `rt-row-${i}` },
        labelSelect(`${p}.label`, "scalar", it.label, (v) => { it.label = v; }),
        h("label", { class: "lbl" }, "min"), numInput(`${p}.min`, () => it.min, (v) => { it.min = v; }, false),
        h("label", { class: "lbl" }, "max"), numInput(`${p}.max`, () => it.max, (v) => { it.max = v; }, false),
        ...generationFields(p, it),
        errorHint(it),
        removeButton(`rt-remove-${i}`, () => {
          items.splice(i, 1);
          if (!items.length) delete spec.realtime_info;
        }));
    });
    const add = h("button", {
      "data-testid": "rt-add", onclick: () => {
        (spec.realtime_info ??= []).push(newRealtimeInfo(labelsOf("scalar").includes("CoMVelX") ? "CoMVelX" : labelsOf("scalar")[0]));
        edited(true);
      },
    }, "+ real-time scalar");
    return section("Real-time scalars (realtime_info)", "realtime_info", ...rows, add);
  }

  function renderRealtimePositions(spec: SpecForm) {
    const items: any[] = spec.realtime_positions ?? [];
    const rows = items.map((it, i) => {
      const p = `realtime_positions[${i}]`;
      const vec = (key: "min" | "max") => h("span", { class: "vec" }, h("label", { class: "lbl" }, key),
        ...[0, 1, 2].map((k) => numInput(`${p}.${key}[${k}]`, () => it[key]?.[k], (v) => {
          if (!Array.isArray(it[key])) it[key] = [0, 0, 0];
          it[key][k] = v;
        }, false, { placeholder: "xyz"[k] })));
      const ho = h("input", { type: "checkbox", checked: !!it.horizontal_only });
      ho.addEventListener("change", () => {
        if (ho.checked) it.horizontal_only = true;
        else delete it.horizontal_only;
        edited();
      });
      return h("div", { class: "item-row", "data-testid": `rp-row-${i}` },
        labelSelect(`${p}.label`, "position", it.label, (v) => { it.label = v; }),
        vec("min"), vec("max"), ...generationFields(p, it),
        h("label", { class: "check" }, field(`${p}.horizontal_only`, ho), "horizontal only"),
        errorHint(it),
        removeButton(`rp-remove-${i}`, () => {
          items.splice(i, 1);
          if (!items.length) delete spec.realtime_positions;
        }));
    });
    const add = h("button", {
      "data-testid": "rp-add", onclick: () => {
        (spec.realtime_positions ??= []).push(newRealtimePosition(labelsOf("position").includes("LeftHand") ? "LeftHand" : labelsOf("position")[0]));
        edited(true);
      },
    }, "+ real-time position");
    return section("Real-time positions (realtime_positions)", "realtime_positions", ...rows, add);
  }

  function renderRewards(spec: SpecForm) {
    const rows = rewardRows(spec).map((r) => {
      if (!r.auto) {
        const it = spec.rewards[r.index];
        const p = r.path;
        const obj = select(["maximize", "minimize"], it.objective ?? "maximize");
        obj.addEventListener("change", () => { it.objective = obj.value; edited(); });
        return h("div", { class: "item-row reward", "data-testid": `reward-row-${r.name}`, "data-term": r.name },
          labelSelect(`${p}.label`, "scalar", it.label, (v) => { it.label = v; }),
          field(`${p}.objective`, obj),
          h("label", { class: "lbl" }, "tol_min"), numInput(`${p}.tol_min`, () => it.tol_min, (v) => { it.tol_min = v; }, false),
          h("label", { class: "lbl" }, "tol_max"), numInput(`${p}.tol_max`, () => it.tol_max, (v) => { it.tol_max = v; }, false),
          h("label", { class: "lbl" }, "priority"), numInput(`${p}.priority`, () => it.priority, (v) => { it.priority = v; }, false),
          removeButton(`reward-remove-${r.index}`, () => {
            spec.rewards.splice(r.index, 1);
            if (!spec.rewards.length) delete spec.rewards;
          }));
      }
      const [sec, i] = r.source as [RealtimeSection, number];
      const item = spec[sec][i];
      const p = r.path;
      const num = (key: "tol_min" | "tol_max" | "priority") =>
        numInput(`${p}.${key}`, () => item.error_reward?.[key], (v) => setErrorReward(spec, sec, i, key, v),
          true, { placeholder: String(r[key]) });
      return h("div", { class: "item-row reward auto", "data-testid": `reward-row-${r.name}`, "data-term": r.name, "data-auto": "1" },
        h("span", { class: "term-name" }, r.name), h("span", { class: "badge" }, "auto"),
        h("span", { class: "objective" }, "minimize error"),
        h("label", { class: "lbl" }, "tol_min"), num("tol_min"),
        h("label", { class: "lbl" }, "tol_max"), num("tol_max"),
        h("label", { class: "lbl" }, "priority"), num("priority"),
        h("span", { class: "hint" }, `from ${sec}[${i}]`));
    });
    const add = h("button", {
      "data-testid": "reward-add", onclick: () => {
        (spec.rewards ??= []).push(newReward("HeadHeightRelFeet"));
        edited(true);
      },
    }, "+ reward");
    return section("Conditional rewards", "rewards", ...rows, add);
  }

  function renderSymmetry(spec: SpecForm) {
    const pairs = Object.entries(desc?.limb_pairs ?? {});
    const table = h("table", { class: "grid" },
      h("tr", {}, h("th", {}, "limb pair"), h("th", {}, "left / right"), h("th", {}, "S"), h("th", {}, "A")));
    for (const [pair, lr] of pairs) {
      const mode = symmetryOf(spec, pair);
      const boxes = (["S", "A"] as const).map((m) => {
        const b = h("input", { type: "checkbox", checked: mode === m, "data-testid": `sym-${pair}-${m}` });
        b.addEventListener("change", () => {
          setSymmetry(spec, pair, m, b.checked);
          const now = symmetryOf(spec, pair);
          for (const o of table.querySelectorAll<HTMLInputElement>(`input[data-pair="${pair}"]`)) {
            o.checked = o.dataset.mode === now;
          }
          edited();
        });
        b.dataset.pair = pair;
        b.dataset.mode = m;
        return b;
      });
      table.append(h("tr", {}, h("td", {}, pair), h("td", { class: "hint" }, `${lr.left} / ${lr.right}`),
        h("td", {}, field(`symmetry.${pair}`, boxes[0])), h("td", {}, boxes[1])));
    }
    return section("Symmetry (S: same, A: antisymmetric)", "symmetry", table);
  }

  function renderLocks(spec: SpecForm) {
    const groundOk = desc?.ground_ok ?? [];
    const table = h("table", { class: "grid" },
      h("tr", {}, h("th", {}, "body"), h("th", { title: "rotation" }, "R"), h("th", { title: "translation" }, "T"),
        h("th", { title: "may touch the ground (termination.allowed_contacts)" }, "ground")));
    const contacts = contactsOf(spec, groundOk);
    for (const body of desc?.bodies ?? []) {
      const now = locksOf(spec, body);
      const boxes = (["rotation", "translation"] as const).map((k) => {
        const b = h("input", { type: "checkbox", checked: now.has(k), "data-testid": `lock-${body}-${k[0].toUpperCase()}` });
        b.addEventListener("change", () => { setLock(spec, body, k, b.checked); edited(); });
        return b;
      });
      const ground = h("input", { type: "checkbox", checked: contacts.has(body), "data-testid": `contact-${body}` });
      ground.addEventListener("change", () => { setContact(spec, body, ground.checked, groundOk); edited(); });
      table.append(h("tr", {}, h("td", {}, body), h("td", {}, field(`locks.${body}`, boxes[0])), h("td", {}, boxes[1]),
        h("td", {}, ground)));
    }
    return section("Bodies: locks (R: rotation, T: translation) and ground contact", "locks", table,
      (() => {
        const e = h("span", { class: "field-error", "data-path": "termination.allowed_contacts", "data-testid": "error-termination.allowed_contacts" });
        e.hidden = true;
        return e;
      })());
  }

  function renderPhysics(spec: SpecForm) {
    const ph = () => (spec.physics ??= {});
    const fix = () => { if (spec.physics && !Object.keys(spec.physics).length) delete spec.physics; };
    const backend = select(["cpu", "mjx"], spec.physics?.backend ?? "cpu");
    backend.addEventListener("change", () => {
      if (backend.value === "cpu") delete ph().backend;
      else ph().backend = backend.value;
      fix();
      edited();
    });
    const defaults: Record<string, string> = { sim_dt: "0.005", ctrl_dt: "0.025", reset_noise_deg: "2" };
    return section("Physics", "physics",
      ...PHYSICS_FIELDS.map((k) => h("div", { class: "row" }, h("label", { class: "lbl wide" }, k),
        numInput(`physics.${k}`, () => spec.physics?.[k], (v) => { setKey(ph(), k, v); fix(); }, true, { placeholder: defaults[k] }))),
      h("div", { class: "row" }, h("label", { class: "lbl wide" }, "backend"), field("physics.backend", backend)));
  }

  function renderTermination(spec: SpecForm) {
    const t = () => (spec.termination ??= {});
    const fix = () => { if (spec.termination && !Object.keys(spec.termination).length) delete spec.termination; };
    const never = h("input", { type: "checkbox", checked: spec.termination?.head_below === null, "data-testid": "term-head-never" });
    never.addEventListener("change", () => {
      if (never.checked) t().head_below = null;
      else delete t().head_below;
      fix();
      edited(true);
    });
    const gc = h("input", { type: "checkbox", checked: spec.termination?.ground_contact !== false });
    gc.addEventListener("change", () => {
      if (gc.checked) delete t().ground_contact;
      else t().ground_contact = false;
      fix();
      edited();
    });
    return section("Termination", "termination",
      h("div", { class: "row" }, h("label", { class: "lbl wide" }, "head_below"),
        spec.termination?.head_below === null ? h("span", { class: "hint" }, "never")
          : numInput("termination.head_below", () => spec.termination?.head_below, (v) => { setKey(t(), "head_below", v); fix(); }, true, { placeholder: "0.6" }),
        h("label", { class: "check" }, never, "never")),
      h("div", { class: "row" }, h("label", { class: "lbl wide" }, "ground_contact"), field("termination.ground_contact", gc)),
      h("div", { class: "row" }, h("label", { class: "lbl wide" }, "max_seconds"),
        numInput("termination.max_seconds", () => spec.termination?.max_seconds, (v) => { setKey(t(), "max_seconds", v); fix(); }, true, { placeholder: "10" })));
  }

  function renderTraining(spec: SpecForm) {
    const tr = () => (spec.training ??= {});
    const fix = () => { if (spec.training && !Object.keys(spec.training).length) delete spec.training; };
    const preset = select(["fast", "walker"], spec.training?.preset ?? "fast", { "data-testid": "training-preset" });
    preset.addEventListener("change", () => { tr().preset = preset.value; edited(); });
    const hidden = h("input", {
      type: "text", placeholder: "e.g. 64, 64", value: Array.isArray(spec.training?.hidden) ? spec.training.hidden.join(", ") : "",
      class: "num wide",
    });
    hidden.addEventListener("input", () => {
      const t = hidden.value.trim();
      if (!t) delete tr().hidden;
      else tr().hidden = t.split(/[\s,]+/).filter(Boolean).map((x) => parseNumber(x));
      fix();
      edited();
    });
    const norm = select([["", "default"], ["true", "true"], ["false", "false"]],
      spec.training?.normalize === undefined ? "" : String(spec.training.normalize));
    norm.addEventListener("change", () => {
      if (norm.value === "") delete tr().normalize;
      else tr().normalize = norm.value === "true";
      fix();
      edited();
    });
    return section("Training", "training",
      h("div", { class: "row" }, h("label", { class: "lbl wide" }, "preset"), field("training.preset", preset),
        h("label", { class: "lbl" }, "hidden"), field("training.hidden", hidden),
        h("label", { class: "lbl" }, "normalize"), field("training.normalize", norm)),
      h("div", { class: "row wrap" }, ...TRAINING_FIELDS.map(([k]) => h("span", { class: "opt" },
        h("label", { class: "lbl" }, k),
        numInput(`training.${k}`, () => spec.training?.[k], (v) => { setKey(tr(), k, v); fix(); }, true, { placeholder: "default" })))));
  }

  // -- validation -------------------------------------------------------------------------

  function clearErrors(): void {
    for (const e of form.querySelectorAll<HTMLElement>(".field-error")) {
      e.textContent = "";
      e.hidden = true;
    }
    for (const i of form.querySelectorAll(".invalid")) i.classList.remove("invalid");
  }

  function showError(err: ApiError): void {
    clearErrors();
    const path = err.path ?? "";
    const fields = [...form.querySelectorAll<HTMLElement>("[data-path]")].map((e) => e.dataset.path!);
    const at = path ? fieldForError(path, fields) : null;
    if (at !== null) {
      const slot = form.querySelector<HTMLElement>(`.field-error[data-path="${CSS.escape(at)}"]`);
      if (slot) {
        slot.textContent = at === path ? (err.rule ?? err.error) : err.error;
        slot.hidden = false;
      }
      const input = form.querySelector<HTMLElement>(`.input[data-path="${CSS.escape(at)}"]`);
      input?.classList.add("invalid");
    }
    say(err.error, false);
  }

  async function validate(): Promise<void> {
    const seq = ++checkSeq;
    try {
      // relative files (a poses library) resolve from the folder the spec is saved in
      const at = /^[A-Za-z0-9_.\-]+(\/[A-Za-z0-9_.\-]+)*\.ya?ml$/.test(store.path) ? `?path=${encodeURIComponent(store.path)}` : "";
      const report = await api.post<any>(`/api/check${at}`, cleanSpec(store.spec));
      if (seq !== checkSeq) return;
      lastError = null;
      clearErrors();
      const terms = (report.rewards ?? []).length;
      const warn = (report.warnings ?? []) as string[];
      say(`valid: ${terms} reward term${terms === 1 ? "" : "s"}, observation ${report.obs_dim}, ` +
        `actions ${report.action_dim}${warn.length ? ` — warnings: ${warn.join("; ")}` : ""}`, true);
      status.dataset.valid = "1";
    } catch (err) {
      if (seq !== checkSeq) return;
      status.dataset.valid = "0";
      if (err instanceof ApiError && err.status === 422) {
        lastError = err;
        showError(err);
      } else {
        say((err as Error).message, false);
      }
    }
  }
  const validateSoon = debounce(() => void validate(), 200);

  /** After an edit: re-render when the structure changed, validate soon. */
  function edited(structural = false): void {
    status.dataset.valid = "pending";
    if (structural) render();
    for (const [el, it] of hints) if (el.isConnected) el.textContent = hintText(it);
    store.update(() => {}, "spec");
    validateSoon();
  }

  // -- loading and saving ----------------------------------------------------------------------

  async function loadCharacter(): Promise<void> {
    const name = String(store.spec.character ?? "walker");
    try {
      desc = await api.get<CharacterDesc>(`/api/character?name=${encodeURIComponent(name)}`);
      const poses = await api.get<{ saved: Record<string, Record<string, number>> }>(`/api/poses?character=${encodeURIComponent(name)}`);
      savedPoses = poses.saved;
    } catch {
      desc = null;
    }
  }

  async function refreshLists(): Promise<void> {
    const files = await api.get<{ path: string }[]>("/api/specs");
    specFiles = files.map((f) => f.path);
    specSelect.innerHTML = "";
    specSelect.append(h("option", { value: "" }, specFiles.length ? "— open a spec —" : "(no specs yet)"));
    for (const f of specFiles) specSelect.append(h("option", { value: f }, f));
  }

  async function setSpec(spec: SpecForm, path: string, yaml = ""): Promise<void> {
    lastError = null;
    pathInput.value = path;
    store.path = path;
    yamlBox.textContent = yaml;
    status.dataset.valid = "pending";
    store.set(clone(spec), "load");
    await loadCharacter();
    render();
    void validate();
  }

  openBtn.addEventListener("click", async () => {
    const p = specSelect.value;
    if (!p) return;
    try {
      const out = await api.get<any>(`/api/specs/${encPath(p)}`);
      if (out.invalid) {
        saveStatus.textContent = `specs/${p} no longer validates (${out.invalid.error}); its YAML is below`;
        yamlBox.textContent = out.yaml;
        return;
      }
      await setSpec(out.spec, out.path, out.yaml);
      saveStatus.textContent = `opened specs/${out.path}`;
    } catch (err) {
      saveStatus.textContent = (err as Error).message;
    }
  });

  fromPresetBtn.addEventListener("click", async () => {
    const name = presetSelect.value;
    if (!name) return;
    const out = await api.get<any>(`/api/presets/${encodeURIComponent(name)}`);
    let path = `${name}.yaml`;
    for (let k = 2; specFiles.includes(path); k++) path = `${name}-${k}.yaml`;
    await setSpec(out.spec, path);
    saveStatus.textContent = `new spec from preset ${name} (not saved yet)`;
  });

  newBtn.addEventListener("click", async () => {
    await setSpec({ character: "walker" }, "new-spec.yaml");
    saveStatus.textContent = "new empty spec (not saved yet)";
  });

  pathInput.addEventListener("input", () => {
    store.path = pathInput.value.trim();
    validateSoon();
  });

  saveBtn.addEventListener("click", async () => {
    const path = pathInput.value.trim();
    if (!path) {
      saveStatus.textContent = "give the spec a path (e.g. my-spec.yaml)";
      return;
    }
    validateSoon.flush?.();
    try {
      const out = await api.put<any>(`/api/specs/${encPath(path)}`, cleanSpec(store.spec));
      lastError = null;
      store.path = out.path;
      pathInput.value = out.path;
      yamlBox.textContent = out.yaml;
      store.set(clone(out.spec), "saved");
      render();
      void validate();
      saveStatus.textContent = `saved specs/${out.path}`;
      saveStatus.dataset.saved = out.path;
      await refreshLists();
    } catch (err) {
      if (err instanceof ApiError && err.status === 422) {
        lastError = err;
        showError(err);
        saveStatus.textContent = `not saved: ${err.error}`;
      } else {
        saveStatus.textContent = `not saved: ${(err as Error).message}`;
      }
    }
  });

  window.addEventListener("anima-tab", (ev) => {
    if ((ev as CustomEvent).detail === "spec") {
      const keep = specSelect.value;
      void refreshLists().then(() => { if ([...specSelect.options].some((o) => o.value === keep)) specSelect.value = keep; });
    }
  });

  // the pose editor changes the initial pose: show it
  store.onChange((_spec, source) => {
    if (source === "pose") {
      void loadCharacter().then(() => {  // the saved poses may have changed
        render();
        validateSoon();
      });
    }
  });

  (async () => {
    try {
      const [l, c, s, p] = await Promise.all([
        api.get<Label[]>("/api/labels"), api.get<string[]>("/api/characters"),
        api.get<Record<string, Record<string, number>>>("/api/scenes"), api.get<{ name: string }[]>("/api/presets"),
      ]);
      labels = l;
      characters = c;
      scenes = s;
      presets = p.map((x) => x.name);
      presetSelect.innerHTML = "";
      for (const n of presets) presetSelect.append(h("option", { value: n }, n));
      if (presets.includes("velocity-run")) presetSelect.value = "velocity-run";
      await refreshLists();
      await setSpec({ character: "walker", rewards: [newReward("HeadHeightRelFeet")] }, "new-spec.yaml");
      el.dataset.ready = "1";
    } catch (err) {
      say(`could not reach the studio server: ${(err as Error).message}`, false);
    }
  })();
}
