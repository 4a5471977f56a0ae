// Comparisons: one scenario, several controllers; overlaid error curves and the measures side by
// side with the paper's Case 1 numbers.

import { api, ApiError } from "../api.js";
import { Chart, line, PALETTE } from "../charts.js";
import { badge, el, num, progressBar, shortId } from "../format.js";

const POLL_MS = 1000;

export async function compareFormPage(view) {
  const presets = (await api("/api/presets")).data;
  const controllers = (await api("/api/presets/case1")).fields.find((f) => f.field === "controller").choices;
  const preset = el("select", { id: "cmp-preset" }, presets.map((p) => el("option", { value: p.name, selected: p.name === "case1" }, p.name)));
  const duration = el("input", { id: "cmp-duration", type: "number", step: "any", value: "4" });
  const checks = el("div", { class: "checks" }, controllers.map((c) => el("label", {}, el("input", { type: "checkbox", value: c, checked: c !== "mpc" }), c)));
  const error = el("div", { class: "form-error", role: "alert" });
  const go = el("button", { id: "start-comparison" }, "Compare");
  go.addEventListener("click", async () => {
    error.textContent = "";
    const chosen = [...checks.querySelectorAll("input:checked")].map((i) => i.value);
    try {
      const body = { preset: preset.value, controllers: chosen, overrides: { duration: Number(duration.value) }, figures: false };
      const row = await api("/api/comparisons", { method: "POST", json: body });
      location.hash = `#/comparisons/${row.id}`;
    } catch (err) {
      error.textContent = err instanceof ApiError ? Object.entries(err.fieldErrors()).map(([f, m]) => (f ? `${f}: ${m}` : m)).join("; ") : String(err);
    }
  });
  view.append(el("h1", {}, "Compare controllers"),
    el("p", { class: "sub" }, "The same plant, disturbance and trajectory for each controller; the paper compares them on Case 1. The MPC baseline uses ipopt over the full model and runs far slower than real time."),
    el("section", { class: "card", style: "max-width:640px" },
      el("div", { class: "field" }, el("label", { for: "cmp-preset" }, "Preset"), preset),
      el("div", { class: "field" }, el("label", { for: "cmp-duration" }, "Duration (s)"), duration),
      el("div", { class: "field" }, el("label", {}, "Controllers"), checks), error, go));
}

function paperTable(paper, controllers) {
  return el("table", { id: "paper-table" },
    el("thead", {}, el("tr", {}, el("th", {}, "Paper, Case 1"), controllers.map((c) => el("th", { class: "num" }, c)))),
    el("tbody", {},
      el("tr", {}, el("td", {}, "settling_time_s"), controllers.map((c) => el("td", { class: "num paper" }, num(paper.settling_time_s[c])))),
      el("tr", {}, el("td", {}, "iterations: PMPC-FTTSMC fewer by (%)"), controllers.map((c) => el("td", { class: "num paper" }, num(paper.iteration_reduction_pct[c])))),
      el("tr", {}, el("td", {}, "settling: PMPC-FTTSMC faster by (%)"), controllers.map((c) => el("td", { class: "num paper" }, num(paper.settling_reduction_pct[c]))))));
}

function metricsTable(table) {
  return el("table", { id: "comparison-table" },
    el("thead", {}, el("tr", {}, el("th", {}, "Measured"), table.columns.map((c) => el("th", { class: "num" }, c)))),
    el("tbody", {}, table.rows.map((r) => el("tr", {}, el("td", {}, r.metric), table.columns.map((c) => el("td", { class: "num" }, num(r.values[c])))))));
}

export async function comparisonPage(view, signal, id) {
  const jobs = el("tbody");
  const results = el("div", { class: "grid two", style: "margin-top:18px" });
  const plot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-compare" }));
  view.append(el("h1", {}, "Comparison ", el("span", { class: "mono" }, shortId(id))),
    el("section", { class: "card" }, el("table", {}, el("thead", {}, el("tr", {}, ["Controller", "Job", "Status", "Progress"].map((h) => el("th", {}, h)))), jobs)),
    el("div", { style: "margin-top:18px" }, plot), results);
  const chart = new Chart(plot.querySelector(".plot-area"), "Overall position error, controllers overlaid", "m", { yaxis: { type: "log", title: { text: "‖p − p_d‖ (m)" }, gridcolor: "#eef1f6" } });
  let drawn = false;

  async function refresh() {
    const cmp = await api(`/api/comparisons/${id}`);
    jobs.replaceChildren(...cmp.jobs.map((j) => el("tr", {}, el("td", {}, j.controller), el("td", {}, el("a", { href: `#/jobs/${j.id}`, class: "mono" }, shortId(j.id))), el("td", {}, badge(j.status)), el("td", {}, progressBar(j.progress)))));
    if (cmp.status !== "done" || drawn) return cmp.status === "done";
    drawn = true;
    const traces = [];
    for (const [i, j] of cmp.jobs.entries()) {
      if (j.status !== "succeeded") continue;
      const c = (await api(`/api/jobs/${j.id}/timeseries?format=json&every=5`)).data;
      traces.push(line(c.t, c.t.map((_, k) => Math.hypot(c.x[k] - c.x_d[k], c.y[k] - c.y_d[k], c.z[k] - c.z_d[k])), j.controller, PALETTE[i]));
    }
    chart.update(traces);
    const paper = await api("/api/paper");
    results.replaceChildren(el("section", { class: "card" }, el("h2", {}, "Measures"), metricsTable(cmp.table)),
      el("section", { class: "card" }, el("h2", {}, "The paper's numbers"), paperTable(paper, cmp.controllers),
        el("p", { class: "hint" }, "Reported in the paper for Case 1; set beside ours as measured, whether or not they agree.")));
    return true;
  }
  if (await refresh()) return;
  const timer = setInterval(async () => { if (await refresh().catch(() => false)) clearInterval(timer); }, POLL_MS);
  signal.addEventListener("abort", () => clearInterval(timer));
}
