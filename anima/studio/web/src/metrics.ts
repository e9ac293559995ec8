// Training metrics (metrics.jsonl rows, as the metrics socket sends them) -> chart series.

export interface Series { x: number[]; y: number[] }
export type SeriesMap = Record<string, Series>;

export interface MetricsMessage { rows: Record<string, unknown>[]; reset?: boolean }

/** The curves the Training view draws, in order. */
export const MAIN_KEYS = [
  "Environment/Cumulative Reward",
  "Environment/Episode Length",
  "Policy/Entropy",
  "Policy/Learning Rate",
];

/** Add a message's rows to the series (a new object; `reset` starts over). Each numeric,
 * finite value of a row with a numeric `step` becomes a point (step, value); nulls
 * (e.g. no episode finished yet) are skipped. */
export function reduceMetrics(prev: SeriesMap, msg: MetricsMessage): SeriesMap {
  const out: SeriesMap = {};
  if (!msg.reset) for (const [k, s] of Object.entries(prev)) out[k] = { x: s.x.slice(), y: s.y.slice() };
  for (const row of msg.rows ?? []) {
    const step = row["step"];
    if (typeof step !== "number" || !Number.isFinite(step)) continue;
    for (const [k, v] of Object.entries(row)) {
      if (k === "step" || !k.includes("/")) continue;
      if (typeof v !== "number" || !Number.isFinite(v)) continue;
      const s = (out[k] ??= { x: [], y: [] });
      s.x.push(step);
      s.y.push(v);
    }
  }
  return out;
}

/** The keys to chart: the main curves, then each reward term with its satisfied
 * fraction, then each tracking error (in first-seen order). */
export function chartKeys(series: SeriesMap): string[] {
  const keys = Object.keys(series);
  const out = MAIN_KEYS.filter((k) => k in series);
  for (const k of keys) if (k.startsWith("Rewards/") && !k.endsWith("/satisfied")) {
    out.push(k);
    if (`${k}/satisfied` in series) out.push(`${k}/satisfied`);
  }
  for (const k of keys) if (k.startsWith("Rewards/") && k.endsWith("/satisfied") && !out.includes(k)) out.push(k);
  for (const k of keys) if (k.startsWith("Tracking/")) out.push(k);
  return out;
}

/** "1h02m", "3m05s", "?" */
export function formatDuration(seconds: number | null | undefined): string {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "?";
  const s = Math.round(seconds);
  if (s >= 3600) return `${Math.floor(s / 3600)}h${String(Math.floor(s / 60) % 60).padStart(2, "0")}m`;
  return `${Math.floor(s / 60)}m${String(s % 60).padStart(2, "0")}s`;
}

/** An SVG polyline's points for a series in a w x h box (y up). */
export function polylinePoints(s: Series, w: number, h: number, pad = 4): string {
  if (!s.x.length) return "";
  const x0 = Math.min(...s.x), x1 = Math.max(...s.x);
  let y0 = Math.min(...s.y), y1 = Math.max(...s.y);
  if (y1 - y0 < 1e-12) { y0 -= 1; y1 += 1; }
  const sx = (x: number) => pad + (x1 > x0 ? (x - x0) / (x1 - x0) : 0.5) * (w - 2 * pad);
  const sy = (y: number) => h - pad - ((y - y0) / (y1 - y0)) * (h - 2 * pad);
  return s.x.map((x, i) => `${sx(x).toFixed(1)},${sy(s.y[i]).toFixed(1)}`).join(" ");
}
