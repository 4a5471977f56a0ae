// Plotly figures with the dashboard's look: phase shading (search green, transition amber,
// docking blue: the colours of the PNG figures, app/report/figures.py PHASE_COLOURS), quiet axes,
// and cheap redraws while a job runs.

/* global Plotly */

export const PHASES = [
  { name: "search", color: "rgba(44,160,44,0.10)", line: "#2ca02c" },
  { name: "transition", color: "rgba(255,159,28,0.18)", line: "#ff9f1c" },
  { name: "docking", color: "rgba(31,119,180,0.11)", line: "#1f77b4" },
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

function baseLayout(yTitle) {
  return {
    margin: { l: 64, r: 14, t: 28, b: 84 },
    font: { family: "Inter, Segoe UI, DejaVu Sans, sans-serif", size: 12, color: "#3a4356" },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff",
    xaxis: { title: { text: "time (s)", standoff: 4 }, gridcolor: "#eef1f6", zeroline: false },
    yaxis: { title: { text: yTitle }, gridcolor: "#eef1f6", zerolinecolor: "#d8dde7", automargin: true },
    legend: { orientation: "h", y: -0.24, yanchor: "top", x: 0, xanchor: "left", font: { size: 11 } },
    showlegend: true,
    uirevision: "keep",
  };
}

/** A live-updatable chart: ``update(traces, shapes)`` redraws at most once per animation frame.
 *
 * The title goes in a heading above the plot (never under Plotly's toolbar); ``note`` is a line
 * of text under the heading that a page can change (``setNote``). */
export class Chart {
  constructor(container, title, yTitle, extra = {}) {
    this.node = container;
    this.heading = document.createElement("h3");
    this.heading.className = "chart-title";
    this.heading.textContent = title;
    this.note = document.createElement("p");
    this.note.className = "chart-note";
    this.note.hidden = true;
    container.before(this.heading, this.note);
    this.layout = { ...baseLayout(yTitle), ...extra };
    this.revision = 0;
    this.pending = null;
    Plotly.newPlot(this.node, [], this.layout, { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["lasso2d", "select2d"] });
  }

  setNote(text) {
    this.note.textContent = text || "";
    this.note.hidden = !text;
  }

  update(traces, shapes = []) {
    const first = this.pending === null;
    this.pending = { traces, shapes };
    if (!first) return;
    requestAnimationFrame(() => {
      const { traces: data, shapes: s } = this.pending;
      this.pending = null;
      // Traces may share arrays that grew in place since the last draw: a new datarevision makes
      // Plotly.react recompute them and autorange the axes (else they keep their first range).
      this.revision += 1;
      Plotly.react(this.node, data, { ...this.layout, shapes: s, datarevision: this.revision });
    });
  }
}

/** A horizontal reference line over [x0, x1] (an actuator limit, a velocity bound). */
export function hline(x0, x1, y, name, color, options = {}) {
  return line([x0, x1], [y, y], name, color, { dash: "dash", width: 1.2, ...options });
}

export function line(x, y, name, color, { dash = "solid", width = 1.8, ...rest } = {}) {
  return { x, y, name, type: "scatter", mode: "lines", line: { color, width, dash }, ...rest };
}

export function bars(x, y, name, color) {
  return { x, y, name, type: "bar", marker: { color } };
}
