// What every view gets: the API, the shared spec state, tab switching.
import type { Api } from "./api";
import type { SpecStore } from "./store";

export type TabName = "spec" | "pose" | "training" | "play";

export interface Ctx {
  api: Api;
  store: SpecStore;
  showTab(name: TabName): void;
}
