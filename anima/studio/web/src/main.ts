// The studio page: a tab shell over the four views.
import "./style.css";
import { Api } from "./api";
import type { Ctx, TabName } from "./ctx";
import { SpecStore } from "./store";
import { mount as mountSpec } from "./views/spec/index";
import { mount as mountPose } from "./views/pose";
import { mount as mountTraining } from "./views/training";
import { mountPlay } from "./play/view";

const TABS: { name: TabName; title: string }[] = [
  { name: "spec", title: "Spec" },
  { name: "pose", title: "Pose" },
  { name: "training", title: "Training" },
  { name: "play", title: "Play" },
];

function start(root: HTMLElement): void {
  const api = new Api("");
  const store = new SpecStore();
  root.innerHTML = "";
  const header = document.createElement("header");
  header.className = "topbar";
  const title = document.createElement("span");
  title.className = "brand";
  title.textContent = "Anima studio";
  header.appendChild(title);
  const nav = document.createElement("nav");
  nav.className = "tabs";
  header.appendChild(nav);
  root.appendChild(header);
  const main = document.createElement("main");
  root.appendChild(main);

  const panels = new Map<TabName, HTMLElement>();
  const buttons = new Map<TabName, HTMLButtonElement>();
  const mounted = new Set<TabName>();

  const ctx: Ctx = { api, store, showTab };
  // for the end-to-end tests and the console: the spec being edited
  (window as unknown as { animaStudio: unknown }).animaStudio = { api, store, showTab };

  function mountView(name: TabName, el: HTMLElement): void {
    if (name === "spec") mountSpec(el, ctx);
    else if (name === "pose") mountPose(el, ctx);
    else if (name === "training") mountTraining(el, ctx);
    else mountPlay(el, api);
  }

  function showTab(name: TabName): void {
    for (const t of TABS) {
      const on = t.name === name;
      panels.get(t.name)!.hidden = !on;
      buttons.get(t.name)!.classList.toggle("active", on);
      buttons.get(t.name)!.setAttribute("aria-selected", String(on));
    }
    if (!mounted.has(name)) {
      mounted.add(name);
      try {
        mountView(name, panels.get(name)!);
      } catch (err) {
        panels.get(name)!.textContent = `this view failed to start: ${(err as Error).message}`;
      }
    }
    if (location.hash !== `#${name}`) history.replaceState(null, "", `#${name}`);
    window.dispatchEvent(new CustomEvent("anima-tab", { detail: name }));
  }

  for (const t of TABS) {
    const b = document.createElement("button");
    b.textContent = t.title;
    b.dataset.testid = `tab-${t.name}`;
    b.setAttribute("role", "tab");
    b.addEventListener("click", () => showTab(t.name));
    nav.appendChild(b);
    buttons.set(t.name, b);
    const panel = document.createElement("section");
    panel.className = `view view-${t.name}`;
    panel.dataset.testid = `view-${t.name}`;
    panel.hidden = true;
    main.appendChild(panel);
    panels.set(t.name, panel);
  }
  const fromHash = location.hash.replace("#", "") as TabName;
  // the spec editor always mounts (the other views read its state)
  mounted.add("spec");
  mountView("spec", panels.get("spec")!);
  showTab(TABS.some((t) => t.name === fromHash) ? fromHash : "spec");
}

start(document.getElementById("app")!);
