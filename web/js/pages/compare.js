// Comparisons: one scenario, several controllers; overlaid error curves, the measures side by side,
// ours beside what the paper reports for that scenario (only Case 1 has numbers), and a link to
// the 3D scene's side-by-side replay.

import { api, ApiError, sceneUrl } from "../api.js";
import { Chart, line, PALETTE } from "../charts.js";
import { badge, el, jobState, num, progressBar, shortId } from "../format.js";
import { pastGroups } from "../groups.js";

const POLL_MS = 1000;

export async function compareFormPage(view, signal, wanted = "case1") {
  const presets = (await api("/api/presets")).data;
  const preset = el("select", { id: "cmp-preset" }, presets.map((p) => el("option", { value: p.name, selected: p.name === wanted }, p.name)));
  const description = el("p", { class: "hint" });
  const duration = el("input", { id: "cmp-duration", type: "number", step: "any" });
  const solver = el("select", { id: "cmp-solver" });
  const solverHint = el("div", { class: "hint" });
  const checks = el("div", { class: "checks" });
  const error = el("div", { class: "form-error", role: "alert" });
  const go = el("button", { id: "start-comparison" }, "Compare");

  async function load(name) {
    const info = await api(`/api/presets/${name}`);
    const field = (f) => info.fields.find((x) => x.field === f);
    description.textContent = info.description;
    duration.value = String(info.config.duration);
    const solverField = field("solver.name");
    solver.replaceChildren(...solverField.choices.map((c) => el("option", { value: c, selected: c === solverField.value }, c)));
    solverHint.textContent = solverField.description;
    const chosen = new Set([...checks.querySelectorAll("input:checked")].map((i) => i.value));
    checks.replaceChildren(...field("controller").choices.map((c) => el("label", {}, el("input", { type: "checkbox", value: c, checked: chosen.size ? chosen.has(c) : true }), c)));
  }
  preset.addEventListener("change", () => load(preset.value));
  await load(preset.value);

  go.addEventListener("click", async () => {
    error.textContent = "";
    const chosen = [...checks.querySelectorAll("input:checked")].map((i) => i.value);
    try {
      const body = { preset: preset.value, controllers: chosen, solver: solver.value, overrides: { duration: Number(duration.value) }, figures: false };
      const row = await api("/api/comparisons", { method: "POST", json: body });
      location.hash = `#/comparisons/${row.id}`;
    } catch (err) {
      error.textContent = err instanceof ApiError ? Object.entries(err.fieldErrors()).map(([f, m]) => (f ? `${f}: ${m}` : m)).join("; ") : String(err);
    }
  });
  view.append(el("h1", {}, "Compare controllers"),
    el("p", { class: "sub" }, "The same plant, disturbance and trajectory for each controller; the paper compares them on Case 1. The MPC baseline solves a nonlinear program with ipopt and runs far slower than real time."),
    el("section", { class: "card narrow" },
      el("div", { class: "field" }, el("label", { for: "cmp-preset" }, "Preset"), preset, description),
      el("div", { class: "field" }, el("label", { for: "cmp-duration" }, "Duration (s)"), duration,
        el("div", { class: "hint" }, "The preset's own duration: settling and the error after settling need the whole run.")),
      el("div", { class: "field" }, el("label", { for: "cmp-solver" }, "MPC solver (solver.name)"), solver, solverHint,
        el("div", { class: "hint" }, "The paper's iteration comparison (Figs. 6-7) needs counts: the QP solvers report none through CasADi, ipopt does. The mpc baseline always uses ipopt.")),
      el("div", { class: "field" }, el("label", {}, "Controllers"), checks,
        el("div", { class: "hint", id: "cmp-mpc-note" }, "The paper compares all three. mpc (the nonlinear MPC baseline) takes minutes on the whole run, the others seconds: the comparison page shows a progress bar per controller.")),
      error, go),
    await pastGroups("comparisons"));
}

const PAPER_MEASURES = {
  settling_time_s: "Settling time (s)",
  mean_iterations: "Mean iterations per sample (Fig. 7)",
  iteration_reduction_pct: "PMPC-FTTSMC: fewer iterations than this one (%)",
  settling_reduction_pct: "PMPC-FTTSMC: faster settling than this one (%)",
};

// What the paper claims for the scenarios it reports no numbers for (section 4.3 and 4.4).
const PAPER_CLAIMS = {
  case2: "For the search-and-docking mission (Case 2) the paper gives no numbers: it reports small overshoots, reduced chattering, attitude kept within the docking bounds (see phases.docking.max_roll_excess_rad and max_pitch_excess_rad, which should be 0), and accurate disturbance estimates.",
};

// Where we give no number beside the paper's, why (the frozen-J reading never settles: SPEC 3b).
const NOT_REACHED = {
  settling_time_s: "not reached",
  settling_reduction_pct: "not reached",
};

function ours(row) {
  if (row.ours !== null || row.paper === null || !NOT_REACHED[row.measure]) return num(row.ours);
  return el("span", { class: "not-reached" }, `${NOT_REACHED[row.measure]} `,
    el("a", { href: "#/compare?preset=case1-ltv", title: "The paper's reading of Eq. 17 (frozen-J) makes the vehicle crab and never settle on Case 1; the LTV reading (SPEC 3b, preset case1-ltv) settles" }, "(why: SPEC 3b)"));
}

function paperTable(paper) {
  const controllers = [...new Set(paper.rows.map((r) => r.controller))];
  const measures = [...new Set(paper.rows.map((r) => r.measure))];
  const cell = (m, c) => paper.rows.find((r) => r.measure === m && r.controller === c);
  return el("div", { class: "table-wrap" }, el("table", { id: "paper-table" },
    el("thead", {}, el("tr", {}, el("th", {}, `Case 1: paper / ours`), controllers.map((c) => el("th", { class: "num" }, c)))),
    el("tbody", {}, measures.map((m) => el("tr", {}, el("td", {}, PAPER_MEASURES[m] || m),
      controllers.map((c) => {
        const r = cell(m, c);
        return el("td", { class: "num" }, r ? [el("span", { class: "paper" }, num(r.paper)), " / ", ours(r)] : "");
      }))))));
}

function paperCard(cmp) {
  const scenario = cmp.jobs.length ? cmp.jobs[0].scenario : "";
  const noCounts = cmp.paper && cmp.paper.rows.some((r) => r.measure === "mean_iterations" && r.ours === null);
  return el("section", { class: "card" }, el("h2", {}, "Beside the paper"),
    cmp.paper ? [paperTable(cmp.paper),
      el("p", { class: "hint" }, el("span", { class: "paper" }, "Purple"), ": reported in the paper for Case 1; ours as measured on this run, whether or not they agree; – where either gives none. ",
        el("b", {}, "not reached"), ": the error never stays within the settling band here. Read literally (pmpc.prediction = frozen-J), the paper's prediction model makes the vehicle crab and never settle on Case 1 (SPEC section 3b); ",
        el("a", { href: "#/compare?preset=case1-ltv" }, "compare case1-ltv"), ", the LTV reading, which settles."),
      noCounts ? el("p", { class: "hint" }, "A controller without iteration counts ran a solver that reports none through CasADi: compare with solver ipopt to fill in the paper's iteration claim.") : null]
      : el("p", { class: "hint", id: "paper-none" }, PAPER_CLAIMS[scenario] || `The paper reports no numbers for ${scenario}; its Case 1 numbers are not set beside other scenarios.`));
}

// What each headline measure is, in words (SPEC section 7; app/sim/metrics.py computes them).
const METRIC_WORDS = {
  settling_time_s: "first time after which ‖p − p_d‖ stays within the settling band",
  rms_error_after_settling_m: "RMS position error after settling",
  max_error_after_settling_m: "largest position error after settling",
  final_error_m: "position error at the last sample",
  "iterations.H.mean": "HMPC (or the mpc baseline's NLP) iterations per step",
  "iterations.S.mean": "SMPC iterations per step",
  "solve_time_ms.H.mean": "HMPC solve time per step",
  "solve_time_ms.S.mean": "SMPC solve time per step",
  "phases.docking.max_roll_excess_rad": "largest roll beyond the docking bounds (0: kept)",
  "phases.docking.max_pitch_excess_rad": "largest pitch beyond the docking bounds (0: kept)",
  transition_duration_s: "achieved SMPC-to-HMPC transition time",
  infeasible_events: "samples where HMPC fell back to its soft form",
  control_effort_Ns: "∫‖τ‖ dt: the force spent",
  chattering_N: "Σ|τ(k+1) − τ(k)| over all axes: how much the force jumps between samples; a large ratio between controllers means one switches its force hard every sample",
  wall_time_s: "computing time of the run",
};

function metricsTable(table) {
  return el("div", { class: "table-wrap" }, el("table", { id: "comparison-table" },
    el("thead", {}, el("tr", {}, el("th", {}, "Measured"), table.columns.map((c) => el("th", { class: "num" }, c)))),
    el("tbody", {}, table.rows.map((r) => el("tr", {}, el("td", { class: "metric-name" }, r.metric, METRIC_WORDS[r.metric] ? el("div", { class: "hint" }, METRIC_WORDS[r.metric]) : null),
      table.columns.map((c) => el("td", { class: "num" }, num(r.values[c]))))))));
}

const AXES = ["surge X (N)", "sway Y (N)", "heave Z (N)", "roll K (N m)", "pitch M (N m)", "yaw N (N m)"];

/** Peak applied |τ| per axis and controller, beside the actuator limit (vehicle.tau_max) where set. */
async function forcesCard(cmp) {
  const done = cmp.jobs.filter((j) => j.metrics && Array.isArray(j.metrics.tau_peak));
  if (!done.length) return null;
  const cfg = await api(`/api/jobs/${done[0].id}/config`);
  const limits = cfg.vehicle.tau_max;
  return el("section", { class: "card", id: "compare-forces" }, el("h2", {}, "Forces in context"),
    el("div", { class: "table-wrap" }, el("table", {},
      el("thead", {}, el("tr", {}, el("th", { class: "keep-case" }, "Peak |τ|"), done.map((j) => el("th", { class: "num" }, j.controller)), el("th", { class: "num" }, "Limit"))),
      el("tbody", {}, AXES.map((name, i) => el("tr", {}, el("td", {}, name), done.map((j) => el("td", { class: "num" }, num(j.metrics.tau_peak[i]))),
        el("td", { class: "num" }, limits ? num(limits[i]) : "none")))))),
    el("p", { class: "hint" }, limits ? "Limit: vehicle.tau_max, the force the plant can apply on each axis."
      : "No actuator limit in this scenario (vehicle.tau_max is null): the plant applies whatever is commanded, so a large peak is a force no real thruster gives. docs/actuators.md gives REMUS-100-class limits to set."));
}

export async function comparisonPage(view, signal, id) {
  const jobs = el("tbody");
  const results = el("div", { class: "grid two", style: "margin-top:18px" });
  const plot = el("div", { class: "card plot" }, el("div", { class: "plot-area", id: "plot-compare" }));
  const replay = el("a", { class: "button secondary", id: "open-comparison-replay", target: "_blank", rel: "noopener", hidden: true }, "Side-by-side replay in 3D ↗");
  view.append(el("div", { class: "row" }, el("h1", {}, "Comparison ", el("span", { class: "mono" }, shortId(id))), el("div", { class: "spacer" }), replay),
    el("section", { class: "card" }, el("div", { class: "table-wrap" }, el("table", {}, el("thead", {}, el("tr", {}, ["Controller", "Job", "Status", "Progress"].map((h) => el("th", {}, h)))), jobs))),
    el("div", { style: "margin-top:18px" }, plot), results);
  const chart = new Chart(plot.querySelector(".plot-area"), "Overall position error, controllers overlaid", "error (m)", { yaxis: { type: "log", dtick: 1, exponentformat: "power", title: { text: "‖p − p_d‖ (m), log scale" }, gridcolor: "#eef1f6", automargin: true } });
  let drawn = false;

  async function refresh() {
    const cmp = await api(`/api/comparisons/${id}`);
    jobs.replaceChildren(...cmp.jobs.map((j) => el("tr", {}, el("td", {}, j.controller, el("div", { class: "hint" }, j.solver)), el("td", {}, el("a", { href: `#/jobs/${j.id}`, class: "mono" }, shortId(j.id))),
      el("td", { class: "reason" }, badge(j.status), j.reason && j.status !== "succeeded" ? el("div", { class: "hint" }, j.reason) : null), el("td", {}, progressBar(j.progress), el("div", { class: "hint" }, jobState(j))))));
    if (cmp.status !== "done" || drawn) return cmp.status === "done";
    drawn = true;
    const traces = [];
    for (const [i, j] of cmp.jobs.entries()) {
      if (j.status !== "succeeded") continue;
      const c = (await api(`/api/jobs/${j.id}/timeseries?format=json&every=5`)).data;
      traces.push(line(c.t, c.t.map((_, k) => Math.hypot(c.x[k] - c.x_d[k], c.y[k] - c.y_d[k], c.z[k] - c.z_d[k])), j.controller, PALETTE[i]));
    }
    chart.update(traces);
    results.replaceChildren(el("section", { class: "card" }, el("h2", {}, "Measures"), metricsTable(cmp.table)),
      el("div", { class: "stack" }, paperCard(cmp), await forcesCard(cmp)));
    const url = await sceneUrl(null, { comparison: cmp.id }).catch(() => null); // the full id: the URL may give a prefix
    if (url) { replay.href = url; replay.hidden = false; }
    return true;
  }
  if (await refresh()) return;
  const timer = setInterval(async () => { if (await refresh().catch(() => false)) clearInterval(timer); }, POLL_MS);
  signal.addEventListener("abort", () => clearInterval(timer));
}
