// What the editor's section renderers share: the form kit, the reference data, the
// last check report, the tab switch.
import type { CharacterDesc, CheckReport, Label } from "../../apitypes";
import type { TabName } from "../../ctx";
import type { FormKit } from "./form";

/** The studio's reference data the form offers (labels, characters, scenes, poses). */
export interface Reference {
  labels: Label[];
  characters: string[];
  scenes: Record<string, Record<string, number>>;
  character: CharacterDesc | null; // the spec's character
  savedPoses: Record<string, Record<string, number>>;
}

export interface Editor {
  kit: FormKit;
  ref: Reference;
  /** the path the spec is (or will be) saved at, inside specs/ */
  specPath(): string;
  showTab(name: TabName): void;
  /** fetch the spec's character (its descriptor and the saved poses) again */
  loadCharacter(): Promise<void>;
  /** call ``show`` with each valid check report: now with the latest one, if any, and
   * after each check while the rendered form stays */
  onReport(show: (report: CheckReport) => void): void;
}
