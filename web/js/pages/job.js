// One job: live plots from its websocket while it runs, then the stored series, figures, metrics,
// events and downloads, and a link that opens it in the 3D scene.

import { api, ENDED, sceneUrl, streamJob } from "../api.js";
import { Chart, DEG, line, PALETTE, phaseShapes } from "../charts.js";
import { badge, el, num, progressBar, shortId } from "../format.js";
import { Series } from "../series.js";

const AXIS_NAMES = ["surge X (N)", "sway Y (N)", "heave Z (N)", "roll K (N m)", "pitch M (N m)", "yaw N (N m)"];
const MAX_POINTS = 2500;
const HEADLINE = [
  ["settling_time_s", "Settling time (s)"], ["rms_error_after_settling_m", "RMS error after settling (m)"],
  ["max_error_after_settling_m", "Max error after settling (m)"], ["final_error_m", "Final error (m)"],
  ["transition_duration_s", "Transition (s)"], ["infeasible_events", "HMPC infeasible steps"],
  ["control_effort_Ns", "Control effort (N s)"], ["chattering_N", "Chattering (N)"],
  ["wall_time_s", "Wall time (s)"], ["real_time_factor", "Real-time factor"],
];

function plotCard(id) {
  return el("div", { class: "card plot" }, el("div", { class: "plot-area", id }));
}

class JobCharts {
  constructor(grid, axisPicker) {
    this.axisPicker = axisPicker;
    this.error = new Chart(grid.querySelector("#plot-error"), "Overall position error ‖p − p_d‖", "m");
    this.attitude = new Chart(grid.querySelector("#plot-attitude"), "Roll and pitch against their bounds", "deg");
    this.iterations = new Chart(grid.querySelector("#plot-iterations"), "Solver iterations per step", "iterations");
    this.weight = new Chart(grid.querySelector("#plot-wh"), "HMPC weight w_H (Eq. 29)", "w_H", { yaxis: { range: [-0.05, 1.05], gridcolor: "#eef1f6", title: { text: "w_H" } } });
    this.tau = new Chart(grid.querySelector("#plot-tau"), "Control forces and moments τ", "N, N m");
    this.disturbance = new Chart(grid.querySelector("#plot-disturbance"), "Disturbance estimate against the truth", "N, N m");
  }

  draw(s) {
    const t = s.t;
    const shapes = phaseShapes(t, s.phase);
    const deg = (a) => a.map((v) => (v === null ? null : v * DEG));
    this.error.update([line(t, s.error, "‖e‖", PALETTE[0])], shapes);
    this.attitude.update([
      line(t, deg(s.roll), "roll φ", PALETTE[0]), line(t, deg(s.pitch), "pitch θ", PALETTE[1]),
      line(t, deg(s.bounds("roll_max")), "roll bounds", PALETTE[0], { dash: "dash", width: 1.2 }),
      line(t, deg(s.bounds("roll_min")), "", PALETTE[0], { dash: "dash", width: 1.2, showlegend: false }),
      line(t, deg(s.bounds("pitch_max")), "pitch bounds", PALETTE[1], { dash: "dot", width: 1.2 }),
      line(t, deg(s.bounds("pitch_min")), "", PALETTE[1], { dash: "dot", width: 1.2, showlegend: false }),
    ], shapes);
    const counted = s.iterH.some((v) => v !== null) || s.iterS.some((v) => v !== null);
    this.iterations.layout.title.text = counted ? "Solver iterations per step" : "Solver iterations per step (this solver reports none)";
    this.iterations.update([line(t, s.iterH, "HMPC", PALETTE[3]), line(t, s.iterS, "SMPC", PALETTE[2])], shapes);
    this.weight.update([line(t, s.wH, "w_H", PALETTE[4], { width: 2.4 })], shapes);
    this.tau.update(s.tau.map((y, i) => line(t, y, AXIS_NAMES[i].split(" (")[0], PALETTE[i], { width: 1.2 })), shapes);
    const i = Number(this.axisPicker.value);
    this.disturbance.update([
      line(t, s.tauD[i], `τ_d ${AXIS_NAMES[i]} (truth)`, "#444", { dash: "dot", width: 1.6 }),
      line(t, s.tauHat[i], "estimate τ̂_d", PALETTE[1]),
    ], shapes);
  }
}

function metricsList(metrics) {
  return el("dl", { class: "kv", id: "metrics" }, HEADLINE.flatMap(([key, label]) => [el("dt", {}, label), el("dd", {}, num(metrics[key]))]));
}

export async function jobPage(view, signal, jobId) {
  const [job, cfg] = await Promise.all([api(`/api/jobs/${jobId}`), api(`/api/jobs/${jobId}/config`)]);
  const status = el("span", {}, badge(job.status));
  const bar = el("div", { style: "width:220px" }, progressBar(job.progress));
  const cancel = el("button", { class: "secondary", onclick: () => api(`/api/jobs/${jobId}/cancel`, { method: "POST" }) }, "Cancel");
  const sceneLink = el("a", { class: "button secondary", target: "_blank", rel: "noopener", id: "open-scene", hidden: true }, "Open in 3D scene ↗");
  const downloads = el("div", { class: "row" },
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/timeseries?format=csv`, download: `${jobId}.csv` }, "CSV"),
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/timeseries?format=parquet`, download: `${jobId}.parquet` }, "Parquet"),
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/config`, download: `${jobId}-config.json` }, "Config"));
  const notice = el("div", { class: "notice", hidden: !job.reason }, job.reason);
  const axisPicker = el("select", { id: "disturbance-axis", "aria-label": "disturbance axis" }, AXIS_NAMES.map((n, i) => el("option", { value: i }, n)));
  const grid = el("div", { class: "grid plots", id: "plots" },
    ["plot-error", "plot-attitude", "plot-iterations", "plot-wh", "plot-tau", "plot-disturbance"].map(plotCard));
  const summary = el("section", { class: "card" }, el("h2", {}, "Measures"), el("p", { class: "hint" }, "Shown when the job ends."));
  const figures = el("section", { class: "card", id: "figures" }, el("h2", {}, "Figures"), el("p", { class: "hint" }, "Rendered when the job ends."));
  const events = el("section", { class: "card" }, el("h2", {}, "Events"), el("p", { class: "hint" }, "–"));
  view.append(
    el("div", { class: "row" }, el("h1", {}, `Job `, el("span", { class: "mono" }, shortId(jobId))), status, bar, el("div", { class: "spacer" }), sceneLink, cancel),
    el("p", { class: "sub" }, `${cfg.name} · ${cfg.controller} · ${cfg.solver.name} · ${cfg.duration} s · k_T1 = ${cfg.allocator.k_T1}, k_T2 = ${cfg.allocator.k_T2} (prescribed transition ${num(cfg.T * (cfg.allocator.k_T2 - cfg.allocator.k_T1))} s)`),
    notice,
    el("div", { class: "row", style: "margin-bottom:12px" }, el("div", { class: "legend-phases" }, el("span", { class: "s" }, "search"), el("span", { class: "t" }, "transition"), el("span", { class: "d" }, "docking")),
      el("div", { class: "spacer" }), el("label", { class: "hint", for: "disturbance-axis" }, "disturbance axis "), axisPicker, downloads),
    grid,
    el("div", { class: "grid two", style: "margin-top:18px" }, summary, events),
    el("div", { style: "margin-top:18px" }, figures));

  sceneUrl(jobId).then((url) => { if (url) { sceneLink.href = url; sceneLink.hidden = false; } }).catch(() => {});
  const charts = new JobCharts(grid, axisPicker);
  const series = new Series(cfg);
  axisPicker.addEventListener("change", () => charts.draw(series));

  async function showEnded(final) {
    status.replaceChildren(badge(final.status));
    bar.replaceChildren(progressBar(final.status === "succeeded" ? 1 : (await api(`/api/jobs/${jobId}`)).progress));
    cancel.hidden = true;
    if (final.reason) { notice.textContent = final.reason; notice.hidden = false; }
    const table = await api(`/api/jobs/${jobId}/timeseries?format=json&every=${Math.max(1, Math.ceil(cfg.duration / cfg.T / MAX_POINTS))}`).catch(() => null);
    if (table) { series.load(table); charts.draw(series); }
    if (final.metrics) summary.replaceChildren(el("h2", {}, "Measures"), metricsList(final.metrics));
    const ev = await api(`/api/jobs/${jobId}/events`);
    events.replaceChildren(el("h2", {}, `Events (${ev.count})`), ev.count
      ? el("table", {}, el("tbody", {}, ev.data.slice(0, 40).map((e) => el("tr", {}, el("td", { class: "num" }, `${num(e.t)} s`), el("td", {}, e.kind), el("td", { class: "hint" }, e.detail)))))
      : el("p", { class: "hint" }, "None."));
    const names = (await api(`/api/jobs/${jobId}/figures`)).data;
    figures.replaceChildren(el("h2", {}, "Figures"), names.length
      ? el("div", { class: "figures" }, names.map((n) => el("figure", {}, el("a", { href: `/api/jobs/${jobId}/figures/${n}.png`, target: "_blank" }, el("img", { src: `/api/jobs/${jobId}/figures/${n}.png`, alt: n, loading: "lazy" })), el("figcaption", {}, n))))
      : el("p", { class: "hint" }, "No figures for this job."));
  }

  if (ENDED.includes(job.status)) {
    await showEnded({ status: job.status, reason: job.reason, metrics: job.metrics });
    return;
  }
  const close = streamJob(jobId, {
    onFrame: (frame) => {
      series.push(frame);
      bar.replaceChildren(progressBar(Math.min(1, frame.t / cfg.duration)));
      status.replaceChildren(badge("running"));
      charts.draw(series);
    },
    onFinal: (final) => { showEnded(final); },
  });
  signal.addEventListener("abort", close);
}
