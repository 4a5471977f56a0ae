// Plotly figures with the dashboard's look: phase shading (search green, transition yellow,
// docking blue, as in the paper's figures), quiet axes, and cheap redraws while a job runs.

/* global Plotly */

export const PHASES = [
  { name: "search", color: "rgba(46,158,91,0.10)", line: "#2e9e5b" },
  { name: "transition", color: "rgba(232,163,23,0.20)", line: "#e8a317" },
  { name: "docking", color: "rgba(42,111,219,0.10)", line: "#2a6fdb" },
];
export const PALETTE = ["#1f5fbf", "#d1495b", "#2e9e5b", "#8d5ac9", "#e8a317", "#00a3a3"];
const DEG = 180 / Math.PI;
export { DEG };

/** Shaded rectangles, one per run of equal phase in ``phase`` over times ``t``. */
export function phaseShapes(t, phase) {
  const shapes = [];
  let start = 0;
  for (let i = 1; i <= t.length; i++) {
    if (i === t.length || phase[i] !== phase[start]) {
      const p = PHASES[phase[start]] || PHASES[0];
      shapes.push({
        type: "rect", xref: "x", yref: "paper", x0: t[start], x1: t[Math.min(i, t.length - 1)], y0: 0, y1: 1,
        fillcolor: p.color, line: { width: 0 }, layer: "below",
      });
      start = i;
    }
  }
  return shapes;
}

function baseLayout(title, yTitle) {
  return {
    title: { text: title, font: { size: 14, color: "#1d2433" }, x: 0.02, xanchor: "left" },
    margin: { l: 58, r: 14, t: 34, b: 64 },
    font: { family: "Inter, Segoe UI, DejaVu Sans, sans-serif", size: 12, color: "#3a4356" },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff",
    xaxis: { ticksuffix: " s", gridcolor: "#eef1f6", zeroline: false },
    yaxis: { title: { text: yTitle }, gridcolor: "#eef1f6", zerolinecolor: "#d8dde7" },
    legend: { orientation: "h", y: -0.12, yanchor: "top", x: 0, xanchor: "left", font: { size: 11 } },
    showlegend: true,
    uirevision: "keep",
  };
}

/** A live-updatable chart: ``update(traces, shapes)`` redraws at most once per animation frame. */
export class Chart {
  constructor(container, title, yTitle, extra = {}) {
    this.node = container;
    this.layout = { ...baseLayout(title, yTitle), ...extra };
    this.pending = null;
    Plotly.newPlot(this.node, [], this.layout, { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["lasso2d", "select2d"] });
  }

  update(traces, shapes = []) {
    const first = this.pending === null;
    this.pending = { traces, shapes };
    if (!first) return;
    requestAnimationFrame(() => {
      const { traces: data, shapes: s } = this.pending;
      this.pending = null;
      Plotly.react(this.node, data, { ...this.layout, shapes: s });
    });
  }
}

export function line(x, y, name, color, { dash = "solid", width = 1.8, ...rest } = {}) {
  return { x, y, name, type: "scatter", mode: "lines", line: { color, width, dash }, ...rest };
}

export function bars(x, y, name, color) {
  return { x, y, name, type: "bar", marker: { color } };
}
