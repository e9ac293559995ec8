// The shapes of the studio API's answers that the page reads (docs/studio.md). The
// spec's own types are generated from anima.spec (spec.generated.ts).
import type { RealtimeInfo, RealtimePosition, RewardTerm } from "./spec.generated";

/** GET /api/labels */
export interface Label { name: string; kind: "scalar" | "position"; unit: string; description: string }

export interface Dof { name: string; joint: string; axis: number[]; range_deg: [number, number]; mirror: number }

/** GET /api/character?name= */
export interface CharacterDesc {
  name: string;
  root: string;
  bodies: string[];
  dofs: Dof[];
  limb_pairs: Record<string, { left: string; right: string }>;
  ground_ok: string[];
  poses: Record<string, Record<string, number>>;
}

/** A row of the check report's ``rewards``: a term as anima.spec derives it. */
export type ReportTerm = Omit<RewardTerm, "source">;

/** What POST /api/check answers for a valid spec (anima.spec.check_report). */
export interface CheckReport {
  obs_dim: number;
  action_dim: number;
  full_action_dim: number;
  rewards: ReportTerm[];
  realtime_info: RealtimeInfo[];
  realtime_positions: RealtimePosition[];
  warnings: string[];
}

/** GET /api/runs, one run */
export interface RunInfo {
  name: string;
  status: "running" | "stopped";
  finished: boolean;
  step: number | null;
  steps_total: number | null;
  eta_s: number | null;
  reward: number | null;
  steps_per_s: number | null;
  metrics_rows: number;
  has_checkpoint: boolean;
  has_spec: boolean;
  returncode: number | null;
}
