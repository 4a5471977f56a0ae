// Sweeps: a grid or a seeded Monte Carlo over numeric config fields (scalars, whole vectors or one
// entry of a vector); the table of points and a chart of a measure against the first field. A sweep
// whose runs end at a docking station is a docking study: the page leads with its success rate and
// 95 % Wilson interval, the p5/p50/p95 envelope of the position error and the entry-plane crossings.

import { api, ApiError } from "../api.js";
import { Chart, DEG, PALETTE } from "../charts.js";
import { degrees } from "../form.js";
import { badge, el, num, progressBar, shortId } from "../format.js";
import { pastGroups } from "../groups.js";

const POLL_MS = 1000;
const FULL_TABLE_ROWS = 200; // a sweep with more points polls its table only every TABLE_EVERY polls
const TABLE_EVERY = 5;
const MAX_PARAMETERS = 4;
const TABLE_MEASURES = 6; // measures in the table: those that vary most across the points first
const ORDERED = [["allocator.k_T1", "allocator.k_T2"]]; // the first must not exceed the second (Eq. 29)
const DOCKED = "#2e9e5b";
const MISSED = "#d1495b";
const pct = (x) => `${(100 * x).toFixed(1)} %`;

/** The envelope as plotly traces: the p5-p95 band filled, the median over it (log axis: a zero is left out). */
function envelopeTraces(band) {
  const positive = (v) => (v === null || v <= 0 ? null : v);
  return [
    { x: band.t, y: band.p95.map(positive), name: "p95", showlegend: false, type: "scatter", mode: "lines", line: { color: "rgba(31,95,191,0.35)", width: 1 } },
    { x: band.t, y: band.p5.map(positive), name: "p5 to p95", type: "scatter", mode: "lines", fill: "tonexty", fillcolor: "rgba(31,95,191,0.16)", line: { color: "rgba(31,95,191,0.35)", width: 1 } },
    { x: band.t, y: band.p50.map(positive), name: "median", type: "scatter", mode: "lines", line: { color: PALETTE[0], width: 2 } },
  ];
}

/** The crossings as green (docked) and red (not) points, and the funnel's mouth as a circle. */
function crossingTraces(crossings) {
  const group = (docked) => crossings.filter((c) => c.docked === docked);
  const trace = (docked, colour, symbol) => {
    const g = group(docked);
    return { x: g.map((c) => c.right_m), y: g.map((c) => c.down_m), text: g.map((c) => shortId(c.job_id)), name: `${docked ? "docked" : "not docked"} (${g.length})`,
      type: "scatter", mode: "markers", marker: { color: colour, size: 8, symbol }, hovertemplate: "%{text}: right %{x:.4f} m, down %{y:.4f} m<extra></extra>" };
  };
  return [trace(true, DOCKED, "circle"), trace(false, MISSED, "x")];
}

/** A measure's unit from its name (app/sim/metrics.py names them so: settling_time_s, chattering_N...). */
const METRIC_UNITS = [["_pct", "%"], ["_Ns", "N s"], ["_ms", "ms"], ["_rad", "rad"], ["_s", "s"], ["_m", "m"], ["_N", "N"], ["_mps", "m/s"]];
export function metricLabel(name) {
  const unit = name.startsWith("solve_time_ms.") ? "ms" : (METRIC_UNITS.find(([suffix]) => name.endsWith(suffix)) || [null, ""])[1];
  const bare = unit && !name.startsWith("solve_time_ms.") ? name.slice(0, name.lastIndexOf("_")) : name;
  return { text: bare.replaceAll("_", " "), unit: unit || (name.startsWith("iterations.") ? "iterations" : name.endsWith("events") ? "count" : "") };
}
const labelled = (name) => { const l = metricLabel(name); return l.unit ? `${l.text} (${l.unit})` : l.text; };

/** How much a measure varies over the points: its range relative to its typical size (0: flat). */
export function spread(summary) {
  if (!summary || summary.count < 2 || summary.min === null || summary.max === null) return -1;
  const scale = Math.max(Math.abs(summary.max), Math.abs(summary.min), 1e-12);
  return (summary.max - summary.min) / scale;
}

/** Computing times, which vary with the machine's load rather than with the swept values. */
const isTiming = (name) => /^(wall_time|build_time|real_time_factor|solve_time_ms\.)/.test(name);

/** The measures in the order the table shows them: those that vary most across the points first,
 * computing times after every measure of the run itself. */
export function rank(metrics, summary) {
  return [...metrics].sort((a, b) => (isTiming(a) - isTiming(b)) || (spread(summary[b]) - spread(summary[a])));
}

/** The default range of a swept field: +-20 % of its value (whole numbers for an integer field),
 * kept on its side of a field it must not pass (k_T1 <= k_T2), so that the defaults submit. */
export function defaultRange(choice, choices) {
  const v = choice.value;
  const round = (x) => (choice.integer ? Math.round(x) : Number(num(x, 4)));
  let lo = round(v * 0.8);
  let hi = round(v * 1.2);
  if (v < 0) [lo, hi] = [hi, lo];
  for (const [first, second] of ORDERED) {
    const other = choices.find((c) => c.name === (choice.name === first ? second : first));
    if (!other || (choice.name !== first && choice.name !== second)) continue;
    if (choice.name === first) hi = Math.min(hi, other.value);
    else lo = Math.max(lo, other.value);
  }
  return [lo, hi];
}

/** The unit of entry ``index`` of a field ("N, N m" over 6 entries: N for the forces, N m for the moments). */
function entryUnit(field, index) {
  const parts = (field.unit || "").split(", ");
  if (index === null || parts.length === 1 || !field.length) return field.unit;
  return parts[Math.min(parts.length - 1, Math.floor((index * parts.length) / field.length))];
}

/** One sweepable field as the page shows it: an angle (rad) in degrees, converted back by ``toConfig``. */
function choice(name, unit, label, value, integer = false) {
  const angle = unit === "rad";
  return { name, label, integer, angle, unit: angle ? "deg" : unit, value: angle ? degrees(value) : value, toConfig: (x) => (angle ? x / DEG : x) };
}

/** Every sweepable choice of a preset's fields: numeric scalars, whole vectors and vector entries. */
function sweepable(fields) {
  const out = [];
  for (const f of fields) {
    if (f.type === "number" || f.type === "integer") out.push(choice(f.field, f.unit, f.field, f.value, f.type === "integer"));
    else if (f.type === "array" && Array.isArray(f.value) && f.value.length && f.value.every((v) => typeof v === "number")) {
      out.push(choice(f.field, f.unit, `${f.field} (every entry)`, f.value[0]));
      f.value.forEach((v, i) => out.push(choice(`${f.field}[${i}]`, entryUnit(f, i), `${f.field}[${i}]`, v)));
    }
  }
  return out;
}

const shownUnit = (unit) => (unit && unit !== "-" ? unit : "");
const breakable = (name) => name.replace(/([._])/g, "$1\u200b"); // a long dotted name may wrap after . or _

/** Field name to its sweepable choice (unit, degrees), from the config schema (the same for every preset). */
async function choicesOf(presetName) {
  const fields = (await api(`/api/presets/${presetName}`)).fields;
  return new Map(sweepable(fields).map((c) => [c.name, c]));
}

export async function sweepFormPage(view) {
  const presets = (await api("/api/presets")).data;
  const preset = el("select", { id: "sw-preset" }, presets.map((p) => el("option", { value: p.name, selected: p.name === "case2" }, p.name)));
  const mode = el("select", { id: "sw-mode" }, el("option", { value: "grid" }, "grid: the listed values"), el("option", { value: "monte_carlo" }, "Monte Carlo: uniform samples in [low, high]"));
  const duration = el("input", { id: "sw-duration", type: "number", step: "any" });
  const samples = el("input", { id: "sw-samples", type: "number", step: "1", min: "1", value: "8" });
  const seed = el("input", { id: "sw-seed", type: "number", step: "1", min: "0", value: "0" });
  const mcOnly = el("div", { class: "row", hidden: true },
    el("div", { class: "field" }, el("label", { for: "sw-samples" }, "Samples (jobs)"), samples),
    el("div", { class: "field" }, el("label", { for: "sw-seed" }, "Seed (same seed, same points)"), seed));
  const rows = el("div", { id: "sw-parameters" });
  const add = el("button", { type: "button", class: "secondary", id: "sw-add" }, "+ Field");
  const error = el("div", { class: "form-error", role: "alert" });
  const go = el("button", { id: "start-sweep" }, "Sweep");
  let choices = [];

  function parameterRow(initial) {
    const field = el("select", { class: "sw-field", "aria-label": "field" }, choices.map((c) => el("option", { value: c.name, selected: c.name === initial }, `${c.label}${shownUnit(c.unit) ? ` (${shownUnit(c.unit)})` : ""}`)));
    const values = el("input", { class: "sw-values", "aria-label": "values" });
    const low = el("input", { class: "sw-low", type: "number", step: "any", "aria-label": "low" });
    const high = el("input", { class: "sw-high", type: "number", step: "any", "aria-label": "high" });
    const remove = el("button", { type: "button", class: "secondary", title: "Remove this field" }, "×");
    const hint = el("div", { class: "hint" });
    const fill = () => {
      const c = choices.find((x) => x.name === field.value);
      const v = c ? c.value : 0;
      const [lo, hi] = c ? defaultRange(c, choices) : [0, 0];
      const grid = [0, 0.25, 0.5, 0.75, 1].map((f) => lo + f * (hi - lo)).map((x) => (c && c.integer ? Math.round(x) : Number(num(x, 4))));
      values.value = [...new Set(grid)].join(", ");
      low.value = String(lo); high.value = String(hi);
      const bound = ORDERED.flat().includes(c ? c.name : "") ? " (kept within k_T1 ≤ k_T2)" : "";
      hint.textContent = c ? `now ${num(v, 4)}${shownUnit(c.unit) ? ` ${shownUnit(c.unit)}` : ""}${bound}` : "";
    };
    field.addEventListener("change", fill);
    fill();
    const node = el("div", { class: "sw-parameter" }, field,
      el("span", { class: "grid-only" }, values), el("span", { class: "mc-only" }, low, " to ", high), remove, hint);
    remove.addEventListener("click", () => { if (rows.children.length > 1) node.remove(); });
    node.range = () => (mode.value === "grid" ? `${field.value} = ${values.value}` : `${field.value} from ${low.value} to ${high.value}`);
    node.field = () => field.value;
    node.read = () => { // in the config's units (radians for an angle typed in degrees)
      const c = choices.find((x) => x.name === field.value);
      const to = (x) => (c ? c.toConfig(Number(x)) : Number(x));
      return mode.value === "grid"
        ? { field: field.value, values: values.value.split(/[,\s]+/).filter(Boolean).map(to) }
        : { field: field.value, low: to(low.value), high: to(high.value) };
    };
    return node;
  }

  function showMode() {
    mcOnly.hidden = mode.value !== "monte_carlo";
    view.querySelectorAll(".grid-only").forEach((n) => { n.hidden = mode.value !== "grid"; });
    view.querySelectorAll(".mc-only").forEach((n) => { n.hidden = mode.value === "grid"; });
  }

  async function load(name) {
    const info = await api(`/api/presets/${name}`);
    choices = sweepable(info.fields);
    duration.value = String(info.config.duration);
    rows.replaceChildren(parameterRow("allocator.k_T1"));
    showMode();
  }
  preset.addEventListener("change", () => load(preset.value));
  mode.addEventListener("change", showMode);
  add.addEventListener("click", () => { if (rows.children.length < MAX_PARAMETERS) { rows.append(parameterRow(choices[0].name)); showMode(); } });

  go.addEventListener("click", async () => {
    error.textContent = "";
    try {
      const body = { preset: preset.value, mode: mode.value, figures: false, overrides: { duration: Number(duration.value) },
        parameters: [...rows.children].map((r) => r.read()) };
      if (mode.value === "monte_carlo") { body.samples = Number(samples.value); body.seed = Number(seed.value); }
      const row = await api("/api/sweeps", { method: "POST", json: body });
      location.hash = `#/sweeps/${row.id}`;
    } catch (err) {
      error.textContent = err instanceof ApiError ? refusal(err, [...rows.children]) : String(err);
    }
  });
  view.append(el("h1", {}, "Parameter sweep"), el("p", { class: "sub" }, "One job per point; the measures aggregated over the points."),
    el("section", { class: "card narrow" },
      el("div", { class: "field" }, el("label", { for: "sw-preset" }, "Preset"), preset),
      el("div", { class: "field" }, el("label", { for: "sw-mode" }, "Mode"), mode),
      el("div", { class: "field" }, el("label", {}, "Fields (a vector as a whole, or one entry of it)"), rows, el("div", { class: "row" }, add)),
      mcOnly,
      el("div", { class: "field" }, el("label", { for: "sw-duration" }, "Duration (s)"), duration,
        el("div", { class: "hint" }, "The preset's own duration by default.")),
      error, go),
    await pastGroups("sweeps"));
  await load(preset.value);
}

/** The server's refusal in words, naming the range to change when a point of the sweep is invalid
 * (loc ["points", i, ...]: the point's config broke a rule, e.g. k_T2 before k_T1). */
function refusal(err, parameterRows) {
  const list = Array.isArray(err.detail) ? err.detail : [{ loc: [], msg: String(err.detail) }];
  return list.map((e) => {
    const loc = (e.loc || []).filter((p) => p !== "body");
    if (loc[0] !== "points") return loc.length ? `${loc.join(".")}: ${e.msg}` : e.msg;
    const named = parameterRows.filter((r) => e.msg.includes(r.field().split(".").pop()));
    const culprits = named.length ? named : parameterRows;
    return `point ${Number(loc[1]) + 1} of the sweep is invalid (${loc.slice(2).join(".") || "config"}: ${e.msg}): change the range ${culprits.map((r) => r.range()).join(" or ")}`;
  }).join("; ");
}

export async function sweepPage(view, signal, id) {
  const picker = el("select", { id: "sw-metric" });
  const table = el("div", { class: "table-wrap" });
  const plot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-sweep" }));
  const head = el("p", { class: "sub" });
  const headline = el("div", { class: "study-rate", id: "study-rate" });
  const studyNote = el("div", { class: "hint", id: "study-note" });
  const progress = el("div", { class: "study-progress", id: "study-progress" });
  const envelopePlot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-envelope" }));
  const crossingPlot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-crossings" }));
  const study = el("section", { class: "card study", id: "study", hidden: true }, headline, studyNote, progress,
    el("div", { class: "study-charts" }, envelopePlot, crossingPlot));
  view.append(el("h1", {}, "Sweep ", el("span", { class: "mono" }, shortId(id))), head, study,
    el("section", { class: "card" }, el("h2", {}, "Points"), table),
    el("div", { class: "sweep-chart" }, el("div", { class: "row", style: "margin-bottom:8px" }, el("label", { for: "sw-metric" }, "Measure "), picker), plot));
  const chart = new Chart(plot.querySelector(".plot-area"), "Measure against the swept value", "");
  let studyCharts = null; // made once the study is shown (a hidden plot would take a default width)
  function makeStudyCharts() {
    const axis = { gridcolor: "#eef1f6", zerolinecolor: "#d8dde7", automargin: true };
    return {
      envelope: new Chart(envelopePlot.querySelector(".plot-area"), "Position error across runs (p5, median, p95)", "", {
        yaxis: { ...axis, title: { text: "||p − p_d|| (m)" }, type: "log", dtick: 1, tickformat: "~g" } }),
      crossings: new Chart(crossingPlot.querySelector(".plot-area"), "Entry-plane crossings against the funnel", "", {
        xaxis: { ...axis, title: { text: "right of the station's axis (m)", standoff: 4 } },
        yaxis: { ...axis, title: { text: "down (m)" }, autorange: "reversed", scaleanchor: "x", scaleratio: 1 } }),
    };
  }
  const known = await choicesOf((await api("/api/presets")).data[0].name);
  const units = new Map([...known].map(([name, c]) => [name, shownUnit(c.unit)]));
  const shownValue = (field, v) => (known.get(field) && known.get(field).angle ? degrees(v) : v); // angles in degrees
  let last = null;

  function draw() {
    if (!last) return;
    const f = last.table.fields[0];
    const m = picker.value;
    const unit = units.get(f) || "";
    const ok = last.table.rows.filter((r) => r.status === "succeeded").sort((a, b) => a.values[f] - b.values[f]);
    chart.layout.xaxis = { ...chart.layout.xaxis, ticksuffix: "", title: { text: unit ? `${f} (${unit})` : f } };
    chart.layout.yaxis = { ...chart.layout.yaxis, title: { text: labelled(m) } };
    const mode = last.mode === "grid" ? "lines+markers" : "markers";
    const y = ok.map((r) => r.metrics[m]);
    chart.setNote(ok.length && y.every((v) => v === null) ? `No point has a value of ${m} (a run too short to settle has none, for example).` : "");
    chart.update([{ x: ok.map((r) => shownValue(f, r.values[f])), y, type: "scatter", mode, name: labelled(m), marker: { size: 9, color: PALETTE[0] }, line: { color: PALETTE[0] } }]);
  }
  picker.addEventListener("change", () => { picker.dataset.chosen = "1"; draw(); });

  /** The study's part of the page: shown once a run has a verdict (a sweep at no station has none). */
  async function drawStudy(sw) {
    study.hidden = !sw.study;
    if (!sw.study) return;
    studyCharts = studyCharts || makeStudyCharts();
    const st = await api(`/api/sweeps/${id}/study`);
    const s = st.summary;
    headline.replaceChildren(el("span", { class: "study-rate-value" }, pct(s.success_rate)),
      el("span", {}, ` docked (${s.docked} of ${s.runs} runs; 95 % Wilson interval ${pct(s.wilson_low)} to ${pct(s.wilson_high)})`));
    headline.dataset.docked = String(s.docked);
    headline.dataset.runs = String(s.runs);
    const notes = [];
    if (s.without_verdict) notes.push(`${s.without_verdict} ended jobs have no verdict (cancelled, or failed before measuring).`);
    if (st.never_crossed) notes.push(`${st.never_crossed} runs never reached the entry plane (not in the crossings chart).`);
    if (st.untraced) notes.push(`${st.untraced} runs stored no error trace (run before this version).`);
    studyNote.textContent = notes.join(" ");
    progress.replaceChildren(...(sw.status === "done" ? [] : [progressBar(sw.done / sw.count), el("div", { class: "hint" }, `${sw.done} of ${sw.count} runs done`)]));
    if (st.envelope) studyCharts.envelope.update(envelopeTraces(st.envelope));
    const r = st.funnel_radius;
    studyCharts.crossings.setNote(`${r === null ? "The runs have different funnel radii: no circle drawn." : `Funnel mouth: radius ${num(r)} m (dashed).`} Drag a box to zoom in.`);
    const circle = r === null ? [] : [{ type: "circle", xref: "x", yref: "y", x0: -r, x1: r, y0: -r, y1: r, line: { color: "#5a6275", dash: "dash", width: 1.2 } }];
    studyCharts.crossings.update(crossingTraces(st.crossings), circle);
  }

  let polls = 0;
  async function refresh() {
    // a big sweep's rows (a thousand) are fetched every few polls; the others fetch only its progress and summary
    const light = last !== null && last.count > FULL_TABLE_ROWS && polls++ % TABLE_EVERY !== 0;
    let sw = await api(`/api/sweeps/${id}${light ? "?rows=false" : ""}`);
    if (light && sw.status === "done") sw = await api(`/api/sweeps/${id}`);
    head.textContent = `${sw.mode === "grid" ? "Grid" : "Monte Carlo"} over ${sw.fields.join(", ")} · ${sw.done} of ${sw.count} done · ${sw.status}`;
    await drawStudy(sw);
    if (light && sw.status !== "done") return false;
    last = sw;
    // the measures that vary most across the points lead; the flat ones and those no point has follow
    const ranked = rank(sw.table.metrics, sw.table.summary);
    if (!picker.options.length || (!picker.dataset.chosen && sw.status === "done")) {
      picker.replaceChildren(...ranked.map((m) => el("option", { value: m, selected: m === ranked[0] }, labelled(m))));
      if (sw.status === "done") picker.dataset.chosen = "1";
    }
    const f = sw.table.fields;
    const shownMetrics = ranked.slice(0, TABLE_MEASURES);
    const flat = sw.table.metrics.filter((m) => spread(sw.table.summary[m]) === 0);
    const withUnit = (x) => (units.get(x) ? `${x} (${units.get(x)})` : x);
    const rows = [...sw.table.rows].sort((a, b) => f.reduce((d, x) => d || a.values[x] - b.values[x], 0));
    const stat = (m, key) => el("td", { class: "num" }, num(sw.table.summary[m] ? sw.table.summary[m][key] : null));
    table.replaceChildren(el("table", { id: "sweep-table" },
      el("thead", {}, el("tr", {}, f.map((x) => el("th", { class: "num wrap keep-case" }, breakable(withUnit(x)))), el("th", {}, "Job"), el("th", {}, "Status"),
        shownMetrics.map((m) => el("th", { class: "num wrap keep-case", "data-metric": m }, breakable(labelled(m)))))),
      el("tbody", {}, rows.map((r) => el("tr", {}, f.map((x) => el("td", { class: "num" }, num(shownValue(x, r.values[x])))), el("td", {}, el("a", { href: `#/jobs/${r.job_id}`, class: "mono" }, shortId(r.job_id))), el("td", {}, badge(r.status)), shownMetrics.map((m) => el("td", { class: "num" }, num(r.metrics[m]))))),
        el("tr", { class: "summary" }, el("td", { colspan: f.length + 2 }, el("b", {}, "min – max")), shownMetrics.map((m) => el("td", { class: "num" }, `${num(sw.table.summary[m] && sw.table.summary[m].min)} – ${num(sw.table.summary[m] && sw.table.summary[m].max)}`))),
        el("tr", { class: "summary" }, el("td", { colspan: f.length + 2 }, el("b", {}, "mean ± std")), shownMetrics.map((m) => el("td", { class: "num" }, `${num(sw.table.summary[m] && sw.table.summary[m].mean)} ± ${num(sw.table.summary[m] && sw.table.summary[m].std)}`))),
        el("tr", { class: "summary" }, el("td", { colspan: f.length + 2 }, el("b", {}, "points with a value")), shownMetrics.map((m) => stat(m, "count"))))),
      el("p", { class: "hint", id: "sweep-order" }, `Rows sorted by ${f.join(", then ")}; the ${shownMetrics.length} measures that vary most across the points lead, computing times last (they vary with the machine's load); pick any in the chart's list.`,
        flat.length ? ` Flat over this sweep: ${flat.map(labelled).join(", ")}.` : ""));
    draw();
    return sw.status === "done";
  }
  if (await refresh()) return;
  const timer = setInterval(async () => { if (await refresh().catch(() => false)) clearInterval(timer); }, POLL_MS);
  signal.addEventListener("abort", () => clearInterval(timer));
}
