// The pose editor: the character in 3D, a slider per DoF, save a named pose, use it
// as the spec's initial pose.
import type { CharacterDesc } from "../apitypes";
import type { Ctx } from "../ctx";
import { ApiError } from "../api";
import { debounce, h } from "../dom";
import { CharacterScene, type ModelDesc } from "../scene3d";
import { applyInitialPose, characterName } from "../specmodel";

export function mount(el: HTMLElement, ctx: Ctx): void {
  const { api, store } = ctx;
  el.innerHTML = "";
  const canvasBox = h("div", { class: "pose-canvas", "data-testid": "pose-canvas" });
  const status = h("div", { class: "status", "data-testid": "pose-status" }, "loading the character…");
  const poseSelect = h("select", { "data-testid": "pose-select" });
  const nameInput = h("input", { type: "text", placeholder: "pose name", "data-testid": "pose-name" });
  const saveBtn = h("button", { "data-testid": "pose-save" }, "Save pose");
  const useBtn = h("button", { "data-testid": "pose-use-initial" }, "Use as initial pose");
  const resetBtn = h("button", { "data-testid": "pose-zero" }, "All zero");
  const sliders = h("div", { class: "pose-sliders" });
  el.append(
    h("div", { class: "pose-layout" },
      canvasBox,
      h("div", { class: "pose-side" },
        h("div", { class: "row" }, h("label", {}, "Load ", poseSelect), resetBtn),
        h("div", { class: "row" }, nameInput, saveBtn, useBtn),
        status,
        sliders)));

  // the spec's character as the character routes name it (a descriptor: from the workspace's root)
  const character = characterName(store.spec, store.path);
  let desc: CharacterDesc | null = null;
  let scene: CharacterScene | null = null;
  let pose: Record<string, number> = {};
  let builtin: Record<string, Record<string, number>> = {};
  let saved: Record<string, Record<string, number>> = {};
  // the name the current pose goes by, while it is unchanged since loaded or saved
  let current: { name: string; kind: "builtin" | "saved" } | null = null;
  const inputs = new Map<string, { range: HTMLInputElement; num: HTMLInputElement }>();

  const say = (text: string, bad = false) => {
    status.textContent = text;
    status.classList.toggle("bad", bad);
  };

  let fkSeq = 0;
  let fkBusy = false;
  let fkAgain = false;
  async function fk(): Promise<void> {
    if (fkBusy) {
      fkAgain = true;
      return;
    }
    fkBusy = true;
    const seq = ++fkSeq;
    try {
      const out = await api.post<{ bodies: Record<string, number[]> }>(
        `/api/character/fk?name=${encodeURIComponent(character)}`, { pose });
      if (seq === fkSeq && scene) {
        scene.setBodies(out.bodies);
        scene.render();
        canvasBox.dataset.posed = String(Number(canvasBox.dataset.posed ?? "0") + 1);
      }
    } catch (err) {
      say((err as Error).message, true);
    } finally {
      fkBusy = false;
      if (fkAgain) {
        fkAgain = false;
        void fk();
      }
    }
  }
  const fkSoon = debounce(() => void fk(), 40);

  function showPose(p: Record<string, number>): void {
    pose = {};
    for (const d of desc?.dofs ?? []) pose[d.name] = p[d.name] ?? 0;
    for (const [name, w] of inputs) {
      w.range.value = String(pose[name] ?? 0);
      w.num.value = String(pose[name] ?? 0);
    }
    void fk();
  }

  function buildSliders(): void {
    sliders.innerHTML = "";
    inputs.clear();
    let joint = "";
    for (const d of desc!.dofs) {
      if (d.joint !== joint) {
        joint = d.joint;
        sliders.appendChild(h("div", { class: "joint-title" }, joint));
      }
      const [lo, hi] = d.range_deg;
      const range = h("input", {
        type: "range", min: lo, max: hi, step: 0.5, value: 0, "data-testid": `pose-slider-${d.name}`,
      });
      const num = h("input", {
        type: "number", min: lo, max: hi, step: 0.5, value: 0, class: "num", "data-testid": `pose-value-${d.name}`,
      });
      const set = (v: number) => {
        if (!Number.isFinite(v)) return;
        v = Math.min(hi, Math.max(lo, v));
        pose[d.name] = v;
        range.value = String(v);
        num.value = String(v);
        current = null;
        fkSoon();
      };
      range.addEventListener("input", () => set(Number(range.value)));
      num.addEventListener("change", () => set(Number(num.value)));
      sliders.appendChild(h("div", { class: "dof-row" },
        h("label", { title: `${lo}..${hi} degrees` }, d.name), range, num));
      inputs.set(d.name, { range, num });
    }
  }

  async function loadPoses(): Promise<void> {
    const out = await api.get<{ builtin: typeof builtin; saved: typeof saved }>(
      `/api/poses?character=${encodeURIComponent(character)}`);
    builtin = out.builtin;
    saved = out.saved;
    poseSelect.innerHTML = "";
    poseSelect.appendChild(h("option", { value: "" }, "— choose a pose —"));
    for (const n of Object.keys(builtin)) poseSelect.appendChild(h("option", { value: `builtin:${n}` }, `${n} (built-in)`));
    for (const n of Object.keys(saved)) poseSelect.appendChild(h("option", { value: `saved:${n}` }, `${n} (saved)`));
  }

  poseSelect.addEventListener("change", () => {
    const v = poseSelect.value;
    if (!v) return;
    const [kind, name] = [v.slice(0, v.indexOf(":")), v.slice(v.indexOf(":") + 1)];
    const p = kind === "saved" ? saved[name] : builtin[name];
    if (!p) return;
    showPose(p);
    nameInput.value = name;
    current = { name, kind: kind as "builtin" | "saved" };
    say(`loaded ${name}`);
  });

  resetBtn.addEventListener("click", () => {
    showPose({});
    current = null;
  });

  saveBtn.addEventListener("click", async () => {
    const name = nameInput.value.trim();
    if (!name) {
      say("give the pose a name", true);
      return;
    }
    try {
      await api.put(`/api/poses/${encodeURIComponent(name)}?character=${encodeURIComponent(character)}`, { pose });
      current = { name, kind: "saved" };
      await loadPoses();
      poseSelect.value = `saved:${name}`;
      say(`saved pose ${name} (poses/${name}.yaml)`);
    } catch (err) {
      const e = err as ApiError;
      say(e.message, true);
    }
  });

  useBtn.addEventListener("click", () => {
    let choice: Parameters<typeof applyInitialPose>[1];
    if (current && current.kind === "builtin") choice = { kind: "builtin", name: current.name };
    else if (current && current.kind === "saved") choice = { kind: "saved", name: current.name, pose: { ...pose } };
    else choice = { kind: "inline", pose: { ...pose } };
    store.update((spec) => applyInitialPose(spec, choice, store.path), "pose");
    say(choice.kind === "inline" ? "the spec's initial pose is this pose (inline angles)"
      : `the spec's initial pose is ${choice.name}`);
  });

  (async () => {
    try {
      desc = await api.get<CharacterDesc>(`/api/character?name=${encodeURIComponent(character)}`);
      const model = await api.get<ModelDesc>(`/api/character/geoms?name=${encodeURIComponent(character)}`);
      scene = new CharacterScene(canvasBox, model);
      buildSliders();
      await loadPoses();
      showPose(desc.poses.stand ?? {});
      current = desc.poses.stand ? { name: "stand", kind: "builtin" } : null;
      say(`${desc.name}: ${desc.dofs.length} DoFs`);
      el.dataset.ready = "1";
    } catch (err) {
      say(`could not load the character: ${(err as Error).message}`, true);
    }
  })();

  // the spec's character may change: rebuild for it
  const unsubscribe = store.onChange((spec, source) => {
    if (characterName(spec, store.path) !== character && source !== "pose") {
      unsubscribe();
      scene?.dispose();
      scene = null;
      mount(el, ctx);
    }
  });
}
