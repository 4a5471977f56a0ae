// Sweeps: a grid over one numeric config field; the table of points and a chart of a measure.

import { api, ApiError } from "../api.js";
import { Chart, PALETTE } from "../charts.js";
import { badge, el, num, shortId } from "../format.js";

const POLL_MS = 1000;

export async function sweepFormPage(view) {
  const presets = (await api("/api/presets")).data;
  const preset = el("select", { id: "sw-preset" }, presets.map((p) => el("option", { value: p.name, selected: p.name === "case2" }, p.name)));
  const fields = (await api("/api/presets/case2")).fields.filter((f) => f.type === "number" || f.type === "integer");
  const field = el("select", { id: "sw-field" }, fields.map((f) => el("option", { value: f.field, selected: f.field === "allocator.k_T1" }, `${f.field}${f.unit && f.unit !== "-" ? ` (${f.unit})` : ""}`)));
  const values = el("input", { id: "sw-values", value: "1200, 1300, 1400, 1500" });
  const duration = el("input", { id: "sw-duration", type: "number", step: "any", value: "21" });
  const error = el("div", { class: "form-error", role: "alert" });
  const go = el("button", { id: "start-sweep" }, "Sweep");
  go.addEventListener("click", async () => {
    error.textContent = "";
    try {
      const body = { preset: preset.value, mode: "grid", figures: false, overrides: { duration: Number(duration.value) },
        parameters: [{ field: field.value, values: values.value.split(/[,\s]+/).filter(Boolean).map(Number) }] };
      const row = await api("/api/sweeps", { method: "POST", json: body });
      location.hash = `#/sweeps/${row.id}`;
    } catch (err) {
      error.textContent = err instanceof ApiError ? Object.entries(err.fieldErrors()).map(([f, m]) => (f ? `${f}: ${m}` : m)).join("; ") : String(err);
    }
  });
  view.append(el("h1", {}, "Parameter sweep"), el("p", { class: "sub" }, "One job per value; the measures aggregated over the points."),
    el("section", { class: "card", style: "max-width:640px" },
      el("div", { class: "field" }, el("label", { for: "sw-preset" }, "Preset"), preset),
      el("div", { class: "field" }, el("label", { for: "sw-field" }, "Field"), field),
      el("div", { class: "field" }, el("label", { for: "sw-values" }, "Values (comma separated)"), values),
      el("div", { class: "field" }, el("label", { for: "sw-duration" }, "Duration (s)"), duration), error, go));
}

export async function sweepPage(view, signal, id) {
  const picker = el("select", { id: "sw-metric" });
  const table = el("div");
  const plot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-sweep" }));
  const head = el("p", { class: "sub" });
  view.append(el("h1", {}, "Sweep ", el("span", { class: "mono" }, shortId(id))), head,
    el("div", { class: "grid two" }, el("section", { class: "card" }, el("h2", {}, "Points"), table),
      el("div", {}, el("div", { class: "row", style: "margin-bottom:8px" }, el("label", { for: "sw-metric" }, "Measure "), picker), plot)));
  const chart = new Chart(plot.querySelector(".plot-area"), "Measure against the swept value", "");
  let last = null;

  function draw() {
    if (!last) return;
    const f = last.table.fields[0];
    const m = picker.value;
    const ok = last.table.rows.filter((r) => r.status === "succeeded");
    chart.layout.xaxis = { ...chart.layout.xaxis, title: { text: f } };
    chart.layout.yaxis = { ...chart.layout.yaxis, title: { text: m } };
    chart.update([{ x: ok.map((r) => r.values[f]), y: ok.map((r) => r.metrics[m]), type: "scatter", mode: "lines+markers", name: m, marker: { size: 9, color: PALETTE[0] }, line: { color: PALETTE[0] } }]);
  }
  picker.addEventListener("change", draw);

  async function refresh() {
    const sw = await api(`/api/sweeps/${id}`);
    last = sw;
    head.textContent = `${sw.mode} over ${sw.fields.join(", ")} · ${sw.done} of ${sw.count} done · ${sw.status}`;
    if (!picker.options.length) sw.table.metrics.forEach((m) => picker.append(el("option", { value: m }, m)));
    const f = sw.table.fields;
    const shownMetrics = sw.table.metrics.slice(0, 4);
    table.replaceChildren(el("table", { id: "sweep-table" },
      el("thead", {}, el("tr", {}, f.map((x) => el("th", { class: "num" }, x)), el("th", {}, "Job"), el("th", {}, "Status"), shownMetrics.map((m) => el("th", { class: "num" }, m)))),
      el("tbody", {}, sw.table.rows.map((r) => el("tr", {}, f.map((x) => el("td", { class: "num" }, num(r.values[x]))), el("td", {}, el("a", { href: `#/jobs/${r.job_id}`, class: "mono" }, shortId(r.job_id))), el("td", {}, badge(r.status)), shownMetrics.map((m) => el("td", { class: "num" }, num(r.metrics[m]))))),
        el("tr", {}, el("td", { colspan: f.length + 2 }, el("b", {}, "mean ± std")), shownMetrics.map((m) => el("td", { class: "num" }, `${num(sw.table.summary[m].mean)} ± ${num(sw.table.summary[m].std)}`))))));
    draw();
    return sw.status === "done";
  }
  if (await refresh()) return;
  const timer = setInterval(async () => { if (await refresh().catch(() => false)) clearInterval(timer); }, POLL_MS);
  signal.addEventListener("abort", () => clearInterval(timer));
}
