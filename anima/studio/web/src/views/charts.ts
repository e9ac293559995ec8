// The Training view's curves: one small SVG line chart per metric, in chartKeys' order.
import { h } from "../dom";
import { type SeriesMap, type Series, chartKeys, polylinePoints } from "../metrics";

const CHART_W = 280;
const CHART_H = 90;
const SVG_NS = "http://www.w3.org/2000/svg";

/** A number as the charts and the runs table show it (three digits, "–" for none). */
export function fmt(v: number | null | undefined, digits = 3): string {
  if (v === null || v === undefined || !Number.isFinite(v)) return "–";
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(2);
  return Number(v.toPrecision(digits + 1)).toString();
}

function strokeOf(key: string): string {
  return key.endsWith("/satisfied") ? "#2a9d5b" : key.startsWith("Tracking/") ? "#d1495b" : "#2f6fdf";
}

interface Chart { root: HTMLElement; line: SVGPolylineElement; value: HTMLElement; range: HTMLElement }

function newChart(key: string): Chart {
  const svg = document.createElementNS(SVG_NS, "svg");
  svg.setAttribute("viewBox", `0 0 ${CHART_W} ${CHART_H}`);
  svg.setAttribute("width", String(CHART_W));
  svg.setAttribute("height", String(CHART_H));
  const line = document.createElementNS(SVG_NS, "polyline");
  line.setAttribute("fill", "none");
  line.setAttribute("stroke", strokeOf(key));
  line.setAttribute("stroke-width", "1.6");
  svg.appendChild(line);
  const value = h("span", { class: "chart-value" });
  const range = h("div", { class: "chart-range" });
  const root = h("div", { class: "chart", "data-testid": `chart-${key}`, "data-key": key, "data-points": "0" },
    h("div", { class: "chart-title" }, h("span", {}, key), value));
  root.append(svg, range);
  return { root, line, value, range };
}

function drawChart(c: Chart, s: Series): void {
  c.line.setAttribute("points", polylinePoints(s, CHART_W, CHART_H));
  c.root.dataset.points = String(s.x.length);
  c.value.textContent = s.y.length ? fmt(s.y[s.y.length - 1]) : "";
  if (s.y.length) {
    c.range.textContent = `y ${fmt(Math.min(...s.y))} … ${fmt(Math.max(...s.y))}   ` +
      `step ${s.x[0].toLocaleString("en-US")} … ${s.x[s.x.length - 1].toLocaleString("en-US")}`;
  }
}

export class Charts {
  readonly el = h("div", { class: "charts", "data-testid": "charts" });
  private charts = new Map<string, Chart>();

  /** One chart per series (charts of series gone are removed), in chartKeys' order. */
  draw(series: SeriesMap): void {
    const keys = chartKeys(series);
    for (const [k, c] of this.charts) if (!keys.includes(k)) { c.root.remove(); this.charts.delete(k); }
    for (const key of keys) {
      let c = this.charts.get(key);
      if (!c) this.charts.set(key, (c = newChart(key)));
      this.el.appendChild(c.root); // keep the order
      drawChart(c, series[key]);
    }
  }

  clear(): void {
    for (const c of this.charts.values()) c.root.remove();
    this.charts.clear();
  }
}
