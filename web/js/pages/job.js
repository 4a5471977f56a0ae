// One job: live plots from its websocket while it runs, then the stored series, figures, metrics,
// events and downloads, and a link that opens it in the 3D scene.

import { api, ApiError, eventMeanings, jobStatuses, sceneUrl, streamJob } from "../api.js";
import { Chart, DEG, hline, line, PALETTE, phaseShapes } from "../charts.js";
import { isAngle, shown } from "../form.js";
import { badge, el, jobState, num, progressBar, shortId } from "../format.js";
import { inForce, liveEditPanel, valueAt } from "../live.js";
import { Series } from "../series.js";

const AXIS_NAMES = ["surge X (N)", "sway Y (N)", "heave Z (N)", "roll K (N m)", "pitch M (N m)", "yaw N (N m)"];
const VELOCITY_NAMES = ["surge u", "sway v", "heave w"];
const MAX_POINTS = 2500;
const FIGURE_POLL_MS = 1000;
const FIGURE_QUIET_POLLS = 8; // no new figure for this many polls: rendering is over
const STATE_POLL_MS = 1000;
const LIVE_DRAW_MS = 250;
const HEADLINE = [
  ["settling_time_s", "Settling time (s)"], ["rms_error_after_settling_m", "RMS error after settling (m)"],
  ["max_error_after_settling_m", "Max error after settling (m)"], ["final_error_m", "Final error (m)"],
  ["prescribed_transition_s", "Prescribed transition (s)"], ["transition_duration_s", "Achieved transition (s)"],
  ["k_T1_used", "Transition started at (sample)"],
  ["infeasible_events", "HMPC infeasible steps"], ["control_effort_Ns", "Control effort (N s)"],
  ["chattering_N", "Chattering, total variation of τ (N)"], ["wall_time_s", "Wall time (s)"],
  ["real_time_factor", "Real-time factor"],
];
const PLOTS = ["plot-error", "plot-attitude", "plot-velocity", "plot-heading", "plot-iterations", "plot-solve", "plot-wh", "plot-tau", "plot-disturbance"];
const NAVIGATION_PLOTS = ["plot-nav-position", "plot-nav-error"]; // acoustic navigation runs only
const ACTUATOR_PLOTS = ["plot-fins"]; // runs on a propeller and fins (vehicle.actuation) only
const actuated = (cfg) => Boolean(cfg.vehicle && cfg.vehicle.actuation && cfg.vehicle.actuation !== "generalized");
const POSITION_NAMES = ["x", "y", "z"];
const SATURATED = "rgba(209,73,91,0.16)"; // the samples an axis's command went beyond vehicle.tau_max

function plotCard(id) {
  return el("div", { class: "card plot" }, el("div", { class: "plot-area", id }));
}

const deg = (a) => a.map((v) => (v === null || v === undefined ? null : v * DEG));

/** Angles (rad) as a continuous curve in degrees (no jump of 360 where they wrap at ±180), shifted
 * by whole turns to start nearest ``near`` (the curve it is drawn against). */
function unwrapped(a, near = null) {
  const out = [];
  let prev = null;
  for (const value of a) {
    if (value === null || value === undefined) { out.push(null); continue; }
    let v = value * DEG;
    if (prev !== null) v += 360 * Math.round((prev - v) / 360);
    out.push(v);
    prev = v;
  }
  const k = near ? out.findIndex((v, i) => v !== null && near[i] !== null && near[i] !== undefined) : -1;
  const shift = k < 0 ? 0 : 360 * Math.round((near[k] - out[k]) / 360);
  return shift ? out.map((v) => (v === null ? null : v + shift)) : out;
}

/** Shaded spans over the runs of samples ``runs`` ([k0, k1] pairs) of times ``t``, above the phases. */
function spans(t, runs, color) {
  return runs.map(([k0, k1]) => ({
    type: "rect", xref: "x", yref: "paper", x0: t[k0], x1: t[Math.min(k1 + 1, t.length - 1)], y0: 0, y1: 1,
    fillcolor: color, line: { width: 0 }, layer: "below",
  }));
}

/** A legend entry for shapes (which Plotly leaves out of the legend): a square of their colour. */
const legendSwatch = (name, color) => ({ x: [null], y: [null], name, type: "scatter", mode: "markers", marker: { symbol: "square", size: 12, color }, hoverinfo: "skip" });

class JobCharts {
  constructor(grid, axisPicker, cfg, solver) {
    this.axisPicker = axisPicker;
    this.cfg = cfg;
    this.solver = solver;
    this.navigated = cfg.navigation && cfg.navigation.kind === "acoustic";
    const chart = (id, title, y, extra) => new Chart(grid.querySelector(`#${id}`), title, y, extra);
    this.error = chart("plot-error", "Overall position error ‖p − p_d‖", "error (m)");
    this.attitude = chart("plot-attitude", "Roll and pitch against their bounds", "angle (deg)");
    this.velocity = chart("plot-velocity", "Body velocities", "velocity (m/s)");
    this.heading = chart("plot-heading", "Heading ψ against the path tangent", "heading (deg)");
    this.iterations = chart("plot-iterations", "Solver iterations per step", "iterations");
    this.solve = chart("plot-solve", "Solve time per step", "solve time (ms)");
    this.weight = chart("plot-wh", "HMPC weight w_H (Eq. 29)", "w_H", { yaxis: { range: [-0.05, 1.05], gridcolor: "#eef1f6", title: { text: "w_H (-)" }, automargin: true } });
    this.tau = chart("plot-tau", "Control force τ on one axis", "force (N)");
    this.disturbance = chart("plot-disturbance", "Disturbance estimate against the truth", "force (N)");
    if (actuated(cfg)) this.fins = chart("plot-fins", "Fin angles against their limits", "angle (deg)");
    if (this.navigated) {
      this.navPosition = chart("plot-nav-position", "True position and the navigation's estimate", "position (m)");
      this.navError = chart("plot-nav-error", "Navigation error ‖p̂ − p‖ and the USBL fixes", "error (m)");
    }
  }

  draw(s) {
    const t = s.t;
    const t0 = t.length ? t[0] : 0;
    const t1 = t.length ? t[t.length - 1] : 0;
    const shapes = phaseShapes(t, s.phase);
    this.error.update([line(t, s.error, "‖e‖", PALETTE[0])], shapes);
    this.attitude.update([
      line(t, deg(s.roll), "roll φ", PALETTE[0]), line(t, deg(s.pitch), "pitch θ", PALETTE[1]),
      line(t, deg(s.bounds("roll_max")), "roll bounds", PALETTE[0], { dash: "dash", width: 1.2 }),
      line(t, deg(s.bounds("roll_min")), "", PALETTE[0], { dash: "dash", width: 1.2, showlegend: false }),
      line(t, deg(s.bounds("pitch_max")), "pitch bounds", PALETTE[1], { dash: "dot", width: 1.2 }),
      line(t, deg(s.bounds("pitch_min")), "", PALETTE[1], { dash: "dot", width: 1.2, showlegend: false }),
    ], shapes);

    const velocity = s.nu.slice(0, 3).map((y, i) => line(t, y, VELOCITY_NAMES[i], PALETTE[i]));
    const pmpc = this.cfg.pmpc || {};
    for (const [bound, i, name] of [[pmpc.sway_max, 1, "sway bound"], [pmpc.heave_max, 2, "heave bound"]]) {
      if (bound === null || bound === undefined || !t.length) continue;
      velocity.push(hline(t0, t1, bound, `${name} ±${num(bound)}`, PALETTE[i]), hline(t0, t1, -bound, "", PALETTE[i], { showlegend: false }));
    }
    this.velocity.update(velocity, shapes);

    const psi = unwrapped(s.psi);
    const heading = [line(t, psi, "heading ψ", PALETTE[0])];
    if (s.has(s.psiPath)) heading.push(line(t, unwrapped(s.psiPath, psi), "path tangent ψ_path", "#444", { dash: "dot", width: 1.6 }));
    this.heading.setNote(s.has(s.psiPath) || !t.length ? "" : "This run did not record the path-tangent heading (psi_path).");
    this.heading.update(heading, shapes);

    const counted = s.has(s.iterH) || s.has(s.iterS);
    this.iterations.setNote(counted || !t.length ? ""
      : `No counts to plot: ${this.solver} reports no iteration count through CasADi. Run with solver ipopt (field solver.name) to count iterations, as the paper's Figs. 6-7 do.`);
    this.iterations.update([line(t, s.iterH, "HMPC", PALETTE[3]), line(t, s.iterS, "SMPC", PALETTE[2])], shapes);
    const untimed = s.has(s.solveH) || s.has(s.solveS) || !t.length ? "" : "This run timed no solve (no C compiler for the native batches, or a run stored before solve times were streamed).";
    const robust = robustRange([...s.solveH, ...s.solveS]);
    const solve = [line(t, s.solveH, "HMPC (with its fallbacks)", PALETTE[3]), line(t, s.solveS, "SMPC", PALETTE[2])];
    this.solve.layout.yaxis = { ...this.solve.layout.yaxis, range: robust ? [0, robust.top] : undefined, autorange: !robust };
    if (robust && robust.spikes) {
      const spikes = [s.solveH, s.solveS].flatMap((y) => y.map((v, k) => [t[k], v]).filter(([, v]) => v > robust.top));
      solve.push({ x: spikes.map(([x]) => x), y: spikes.map(() => robust.top), text: spikes.map(([, v]) => `${num(v)} ms`), type: "scatter", mode: "markers",
        name: `spikes above ${num(robust.top)} ms (hover for each)`, marker: { symbol: "triangle-up", size: 8, color: PALETTE[1] }, hovertemplate: "t = %{x} s: %{text}<extra></extra>", cliponaxis: false });
    }
    this.solve.setNote(untimed || (robust && robust.spikes ? `Axis up to 1.5 × the 99th percentile (${num(robust.p99)} ms); ${robust.spikes} spikes above it, the largest ${num(robust.max)} ms, marked ▲ at the top.` : ""));
    this.solve.update(solve, shapes);
    this.weight.update([line(t, s.wH, "w_H", PALETTE[4], { width: 2.4 })], shapes);

    const i = Number(this.axisPicker.value);
    const unit = i < 3 ? "force (N)" : "moment (N m)";
    const tau = [];
    if (s.has(s.tauMin[i]) && s.tauMin[i].length === t.length) {
      tau.push(line(t, s.tauMin[i], "", PALETTE[i], { width: 0, showlegend: false, hoverinfo: "skip" }),
        line(t, s.tauMax[i], "τ envelope (min–max between frames)", PALETTE[i], { width: 0, fill: "tonexty", fillcolor: "rgba(31,95,191,0.22)", hoverinfo: "skip" }));
    }
    tau.push(line(t, s.tau[i], `τ applied, ${AXIS_NAMES[i].split(" (")[0]}`, PALETTE[i]));
    if (s.has(s.tauCmd[i])) tau.push(line(t, s.tauCmd[i], "τ commanded", "#444", { dash: "dot", width: 1.4 }));
    const limit = this.cfg.vehicle.tau_max ? this.cfg.vehicle.tau_max[i] : null;
    let saturation = [];
    if (limit !== null && t.length) {
      tau.push(hline(t0, t1, limit, `actuator limit ±${num(limit)}`, PALETTE[1]), hline(t0, t1, -limit, "", PALETTE[1], { showlegend: false }));
      const runs = s.saturatedRuns(i, limit);
      saturation = spans(t, runs, SATURATED);
      if (runs.length) tau.push(legendSwatch("saturated: commanded beyond the limit", SATURATED.replace("0.16", "0.45")));
      const share = runs.reduce((n, [k0, k1]) => n + k1 - k0 + 1, 0) / t.length;
      this.tau.setNote(`Saturated ${num(100 * share, 2)} % of the samples shown on this axis (shaded red): the plant applies the command clipped to vehicle.tau_max.`);
    } else {
      this.tau.setNote(t.length ? "No actuator limit on this run (vehicle.tau_max is null): nothing saturates." : "");
    }
    this.tau.layout.yaxis = { ...this.tau.layout.yaxis, title: { text: unit } };
    this.tau.heading.textContent = `Control ${i < 3 ? "force" : "moment"} τ, ${AXIS_NAMES[i]}`;
    this.tau.update(tau, [...shapes, ...saturation]);

    this.disturbance.layout.yaxis = { ...this.disturbance.layout.yaxis, title: { text: unit } };
    this.disturbance.heading.textContent = `Disturbance estimate against the truth, ${AXIS_NAMES[i]}`;
    const lumped = s.lumped(i);
    const current = this.cfg.current && this.cfg.current.speed > 0;
    this.disturbance.setNote(lumped ? "In a current the observer's truth is the lumped disturbance: τ_d of Eq. 54 plus the current's effect (app/sim/model.py current_effect, Fossen 2011 §10.3)."
      : current && t.length ? "Live frames carry τ_d only: the current's share of the lumped disturbance is drawn when the run ends." : "");
    this.disturbance.update([
      ...(lumped ? [line(t, lumped, "lumped truth τ_d + current's effect", "#222", { width: 1.6 })] : []),
      line(t, s.tauD[i], lumped ? "τ_d (Eq. 54 alone)" : "τ_d (truth)", "#444", { dash: "dot", width: 1.6 }),
      line(t, s.tauHat[i], "estimate τ̂_d", PALETTE[1]),
    ], shapes);
    if (this.navigated) this.drawNavigation(s, shapes);
    if (this.fins) this.drawFins(s, shapes);
  }

  /** Each fin's angle (the state that acted, app/sim/actuators.py) against its angle limit. */
  drawFins(s, shapes) {
    const t = s.t;
    const fins = s.fins();
    const traces = fins.map((name, j) => line(t, deg(s.act[name]), name.replace("_", " "), PALETTE[j]));
    const limit = fins.map((name) => s.actLimits[name]).find((v) => v !== undefined);
    if (limit !== undefined && t.length) {
      traces.push(hline(t[0], t[t.length - 1], limit * DEG, `angle limit ±${num(limit * DEG)}°`, "#444"),
        hline(t[0], t[t.length - 1], -limit * DEG, "", "#444", { showlegend: false }));
    }
    const prop = s.act.prop ? s.act.prop[s.act.prop.length - 1] : null;
    this.fins.setNote(!fins.length ? (t.length ? "No fin angles in this run's series." : "")
      : prop === null || prop === undefined ? "" : `Propeller now at ${num(prop * 60)} rpm${s.actLimits.prop ? ` (limit ${num(s.actLimits.prop * 60)} rpm)` : ""}.`);
    this.fins.update(traces, shapes);
  }

  /** Truth against the navigation's estimate: x, y, z, and the error with the USBL fixes marked. */
  drawNavigation(s, shapes) {
    const t = s.t;
    this.navPosition.update(POSITION_NAMES.flatMap((name, j) => [
      line(t, s.position[j], `${name} (truth)`, PALETTE[j]),
      line(t, s.estimate[j], `${name}̂ (estimate)`, PALETTE[j], { dash: "dot", width: 2.2 }),
    ]), shapes);
    const error = s.navigationError();
    const traces = [
      ...POSITION_NAMES.map((name, j) => line(t, s.estimate[j].map((v, k) => (v === null || s.position[j][k] === null ? null : v - s.position[j][k])), `${name}̂ − ${name}`, PALETTE[j], { width: 1 })),
      line(t, error, "‖p̂ − p‖", "#222", { width: 2 }),
    ];
    const fixes = s.fixRows();
    if (fixes.length) {
      traces.push({ x: fixes.map((k) => s.fixT[k]), y: fixes.map((k) => error[k]), name: `USBL fix applied (${fixes.length})`, type: "scatter", mode: "markers",
        marker: { symbol: "triangle-down", size: 7, color: PALETTE[4] }, hovertemplate: "fix at t = %{x} s<extra></extra>" });
    }
    this.navError.setNote(fixes.length || !t.length ? ""
      : "The fix instants are in the stored series (usbl_fix_t) and show when the run ends.");
    this.navError.update(traces, shapes);
  }
}

/** The solve-time axis: up to 1.5 × the 99th percentile when single spikes would squash the
 * typical solves (the largest more than 3 × p99), with how many lie above; null: autorange. */
export function robustRange(values) {
  const v = values.filter((x) => x !== null && x !== undefined && Number.isFinite(x)).sort((a, b) => a - b);
  if (v.length < 20) return null;
  const p99 = v[Math.min(v.length - 1, Math.floor(0.99 * v.length))];
  const max = v[v.length - 1];
  if (!(p99 > 0) || max <= 3 * p99) return null;
  const top = 1.5 * p99;
  return { p99, max, top, spikes: v.filter((x) => x > top).length };
}

const DEG_PER_RAD = 180 / Math.PI;

/** The docking verdict, the page's lead once the job has ended: docked or not, why, and the crossing. */
export function verdictBox(metrics) {
  if (!metrics || metrics.docked === null || metrics.docked === undefined) return null;
  const docked = metrics.docked === true;
  const colour = docked ? "#2e9e5b" : "#d1495b";
  const crossing = metrics.dock_time_s === null || metrics.dock_time_s === undefined ? [] : [
    el("div", { class: "hint" },
      `entry plane crossed at ${num(metrics.dock_time_s)} s: miss ${num(metrics.dock_miss_m)} m, `
      + `heading ${num(metrics.dock_heading_error_rad * DEG_PER_RAD)}°, pitch ${num(metrics.dock_pitch_error_rad * DEG_PER_RAD)}° off the axis, `
      + `speed ${num(metrics.dock_speed_mps)} m/s`),
  ];
  return el("section", { class: "card", id: "dock-verdict", "data-docked": String(docked), style: `border-left:6px solid ${colour};margin-bottom:12px;padding:10px 14px` },
    el("div", { style: `font-size:20px;font-weight:600;color:${colour}` }, docked ? "Docked" : "Not docked"),
    ...(docked ? [] : [el("div", { id: "dock-reason" }, metrics.dock_reason || "")]),
    ...crossing);
}

/** What the run's sea and navigation add to its subtitle: a current, acoustic navigation ("" for neither). */
function sea(cfg) {
  const parts = [];
  if (cfg.current && cfg.current.speed > 0) parts.push(`current ${num(cfg.current.speed)} m/s towards ${num(cfg.current.heading * DEG_PER_RAD)}°`);
  if (cfg.navigation && cfg.navigation.kind === "acoustic") parts.push(`acoustic navigation (USBL fixes at ${num(cfg.navigation.usbl_rate)} Hz)`);
  return parts.map((p) => ` · ${p}`).join("");
}

function metricsList(metrics) {
  return el("dl", { class: "kv", id: "metrics" }, HEADLINE.flatMap(([key, label]) => [el("dt", {}, label), el("dd", {}, num(metrics[key]))]));
}

/** Peak |τ| per axis beside the actuator limit (vehicle.tau_max), where one is set. */
function forcesTable(series, cfg, metrics) {
  const limits = cfg.vehicle.tau_max;
  const peaks = metrics && Array.isArray(metrics.tau_peak) ? metrics.tau_peak
    : series.tau.map((y) => y.reduce((m, v) => (v === null ? m : Math.max(m, Math.abs(v))), 0));
  const saturated = metrics && Array.isArray(metrics.saturation_fraction) ? metrics.saturation_fraction : null;
  const commanded = metrics && Array.isArray(metrics.tau_cmd_peak) ? metrics.tau_cmd_peak : null;
  return el("div", { class: "table-wrap" }, el("table", { id: "forces" },
    el("thead", {}, el("tr", {}, el("th", {}, "Axis"), el("th", { class: "num keep-case" }, "Peak |τ|"),
      commanded ? el("th", { class: "num keep-case" }, "commanded") : null, el("th", { class: "num" }, "Limit"),
      el("th", { class: "num" }, "Peak / limit"), saturated ? el("th", { class: "num" }, "Time saturated") : null)),
    el("tbody", {}, AXIS_NAMES.map((name, i) => {
      const limit = limits ? limits[i] : null;
      return el("tr", {}, el("td", {}, name), el("td", { class: "num" }, num(peaks[i])), commanded ? el("td", { class: "num" }, num(commanded[i])) : null,
        el("td", { class: "num" }, limit === null ? "none" : num(limit)),
        el("td", { class: "num" }, limit === null ? "–" : `${num(peaks[i] / limit, 2)}×`),
        saturated ? el("td", { class: "num" }, `${num(100 * saturated[i], 2)} %`) : null);
    }))),
  el("p", { class: "hint" }, limits ? "Limits are vehicle.tau_max: the plant applies the commanded force saturated to them."
    : "No actuator limit is set for this run (vehicle.tau_max is null): the plant applies whatever the controller commands, so a large peak is a force no real thruster gives. docs/actuators.md gives REMUS-100-class limits to set."));
}

const PHASE_NAMES = ["search", "transition", "docking"];

/** The smoothness measures of the applied force (metrics.smoothness, app/sim/metrics.py): per axis its
 * total variation over the run and per phase, its power above the thruster bandwidth and that power's
 * root; with chattering_N (the variation summed over the axes) and the high band's overall RMS. */
export function smoothnessTable(metrics, cfg) {
  const m = metrics && metrics.smoothness;
  if (!m) return el("p", { class: "hint" }, "This run stored no smoothness measures (it was made before they were added).");
  const bandwidth = cfg.metrics ? cfg.metrics.thruster_bandwidth_hz : null;
  const byPhase = m.variation_by_phase_N || {};
  const power = m.high_band_power || [];
  return el("div", {},
    el("div", { class: "table-wrap" }, el("table", { id: "smoothness" },
      el("thead", {},
        el("tr", {}, el("th", { rowspan: 2 }, "Axis"), el("th", { class: "num keep-case", colspan: 4 }, "Total variation of τ"), el("th", { class: "num", colspan: 2 }, `Above ${num(bandwidth)} Hz`)),
        el("tr", {}, el("th", { class: "num" }, "run"), ...PHASE_NAMES.map((p) => el("th", { class: "num" }, p)), el("th", { class: "num" }, "power"), el("th", { class: "num" }, "RMS"))),
      el("tbody", {}, AXIS_NAMES.map((name, i) => el("tr", {}, el("td", {}, name), el("td", { class: "num" }, num((m.variation_N || [])[i])),
        ...PHASE_NAMES.map((p) => el("td", { class: "num" }, num((byPhase[p] || [])[i]))),
        el("td", { class: "num" }, num(power[i])), el("td", { class: "num" }, num(power[i] === undefined ? null : Math.sqrt(power[i])))))))),
    el("dl", { class: "kv", style: "margin-top:8px" },
      el("dt", {}, "Chattering, total variation of τ over all axes"), el("dd", { id: "smooth-chattering" }, num(metrics.chattering_N)),
      el("dt", {}, `RMS of τ above ${num(bandwidth)} Hz, all axes`), el("dd", { id: "smooth-high-band" }, num(m.high_band_rms_N))),
    el("p", { class: "hint" }, `Variation in N on force axes, N m on moment axes: the sum of |τ(k+1) − τ(k)|, a sample's change counted in the phase it ends in. Power: the mean square of τ above metrics.thruster_bandwidth_hz (what a thruster of that bandwidth cannot follow), N² or (N m)².`));
}

/** Runs of the same event (kind and detail) as one row: time span and count. */
export function groupEvents(events) {
  const groups = [];
  for (const e of events) {
    const last = groups[groups.length - 1];
    if (last && last.kind === e.kind && last.detail === e.detail) { last.t1 = e.t; last.count += 1; }
    else groups.push({ kind: e.kind, detail: e.detail, t0: e.t, t1: e.t, count: 1 });
  }
  return groups;
}

function eventsTable(events, meanings) {
  const groups = groupEvents(events);
  return el("div", { class: "table-wrap" }, el("table", { id: "events" },
    el("thead", {}, el("tr", {}, el("th", { class: "num" }, "Time (s)"), el("th", { class: "num" }, "Samples"), el("th", {}, "What happened"))),
    el("tbody", {}, groups.map((g) => el("tr", {},
      el("td", { class: "num" }, g.count > 1 ? `${num(g.t0)} – ${num(g.t1)}` : num(g.t0)),
      el("td", { class: "num" }, g.count > 1 ? `×${g.count}` : "1"),
      el("td", {}, meanings[g.kind] || g.kind, el("div", { class: "hint mono" }, `${g.kind}: ${g.detail}`)))))));
}

function lightbox(src, alt) {
  const close = () => { box.remove(); document.removeEventListener("keydown", onKey); };
  const onKey = (e) => { if (e.key === "Escape") close(); };
  const box = el("div", { class: "lightbox", role: "dialog", "aria-label": alt, onclick: close },
    el("img", { src, alt }), el("div", { class: "hint" }, `${alt} — click or press Esc to close`));
  document.addEventListener("keydown", onKey);
  document.body.append(box);
}

function notFound(view, jobId) {
  view.append(el("h1", {}, "Job not found"),
    el("div", { class: "notice", id: "not-found" }, `There is no job ${jobId}: it may have been deleted. `, el("a", { href: "#/" }, "Back to the jobs")));
}

const jobLink = (id) => el("a", { href: `#/jobs/${id}`, class: "mono" }, shortId(id));

/** Where the job comes from and what came of it: re-run of / re-run as, its comparison or sweep. */
function lineage(job) {
  const parts = [];
  if (job.rerun_of) parts.push(el("span", { id: "rerun-of" }, "re-run of ", jobLink(job.rerun_of)));
  if (job.reruns && job.reruns.length) parts.push(el("span", { id: "reruns" }, "re-run as ", job.reruns.flatMap((id, i) => (i ? [", ", jobLink(id)] : [jobLink(id)]))));
  if (job.comparison_id) parts.push(el("span", { id: "in-group" }, "one of ", el("a", { href: `#/comparisons/${job.comparison_id}` }, `comparison ${shortId(job.comparison_id)}`)));
  if (job.sweep_id) parts.push(el("span", { id: "in-group" }, "a point of ", el("a", { href: `#/sweeps/${job.sweep_id}` }, `sweep ${shortId(job.sweep_id)}`),
    job.point ? ` (${Object.entries(job.point).map(([f, v]) => `${f} = ${num(v)}`).join(", ")})` : ""));
  return el("p", { class: "lineage", hidden: !parts.length }, parts.flatMap((p, i) => (i ? [" · ", p] : [p])));
}

/** The values the edits changed: as submitted, in force now, and when each change took effect. */
function editsTable(config, edits, fields) {
  const info = new Map(fields.map((f) => [f.field, f]));
  const changes = new Map();
  for (const edit of edits) {
    for (const [field, value] of Object.entries(edit.overrides)) {
      if (!changes.has(field)) changes.set(field, []);
      changes.get(field).push({ ...edit, value });
    }
  }
  const text = (field, value) => { // as given ("2deg") or a config value (angles shown in degrees)
    const f = info.get(field) || { field, unit: "" };
    return typeof value === "string" ? value : `${shown(f, value)}${isAngle(f) ? " deg" : ""}`;
  };
  return el("div", { class: "table-wrap" }, el("table", { id: "edits" },
    el("thead", {}, el("tr", {}, el("th", {}, "Field"), el("th", { class: "num" }, "Submitted"), el("th", { class: "num" }, "In force now"), el("th", {}, "Changed at"))),
    el("tbody", {}, [...changes].map(([field, list]) => el("tr", {}, el("td", { class: "mono" }, field),
      el("td", { class: "num" }, text(field, valueAt(config, field))), el("td", { class: "num" }, text(field, list[list.length - 1].value)),
      el("td", {}, list.map((c) => `t = ${num(c.t)} s (sample ${c.k}): ${text(field, c.value)}`).join("; ")))))));
}

function editsCard(config, edits, fields, running) {
  const later = running ? " Live edits join the schedule when the job ends (the panel shows each reply meanwhile)." : "";
  return el("section", { class: "card", id: "edits-card" }, el("h2", {}, "Values in force"),
    edits.length ? [editsTable(config, edits, fields), el("p", { class: "hint" }, `The edit schedule of this run: a re-run applies the same edits at the same samples.${later}`)]
      : el("p", { class: "hint" }, `No edit: the config as submitted is in force.${later}`));
}

function confirmDelete(job, anchor) {
  const box = el("div", { class: "confirm", id: "confirm-delete", role: "alertdialog" },
    `Delete job ${shortId(job.id)}, its events and its files? This cannot be undone. `,
    el("button", { class: "danger", id: "confirm-delete-yes", onclick: async () => {
      try { await api(`/api/jobs/${job.id}`, { method: "DELETE" }); location.hash = "#/"; }
      catch (err) { box.replaceChildren(`Not deleted: ${err.message}`); }
    } }, "Delete"), " ",
    el("button", { class: "secondary", onclick: () => box.remove() }, "Keep it"));
  anchor.after(box);
}

export async function jobPage(view, signal, wanted) {
  let job;
  let cfg;
  try {
    job = await api(`/api/jobs/${encodeURIComponent(wanted)}`);
    cfg = await api(`/api/jobs/${job.id}/config`);
  } catch (err) {
    if (err instanceof ApiError && err.status === 404) { notFound(view, wanted); return; }
    throw err;
  }
  const jobId = job.id; // the full id, whatever prefix the URL gave
  const [{ ended }, fields] = await Promise.all([jobStatuses(), api("/api/presets").then((p) => api(`/api/presets/${p.data[0].name}`)).then((p) => p.fields)]);
  const status = el("span", {}, badge(job.status));
  const bar = el("div", { style: "width:220px" }, progressBar(job.progress));
  const compiling = el("div", { class: "notice compiling", id: "compiling", hidden: true });
  const rerun = async () => {
    try { location.hash = `#/jobs/${(await api(`/api/jobs/${jobId}/rerun`, { method: "POST" })).id}`; }
    catch (err) { notice.textContent = `Not re-run: ${err.message}`; notice.hidden = false; }
  };
  const cancel = el("button", { class: "secondary", id: "cancel-job", onclick: () => api(`/api/jobs/${jobId}/cancel`, { method: "POST" }) }, "Cancel");
  const rerunButton = el("button", { class: "secondary", id: "rerun-job", title: "A new job with the same config and edit schedule; this one stays as it is", onclick: rerun }, "Rerun");
  const deleteButton = el("button", { class: "secondary danger-outline", id: "delete-job", onclick: () => { if (!document.getElementById("confirm-delete")) confirmDelete(job, header); } }, "Delete");
  const sceneLink = el("a", { class: "button secondary", target: "_blank", rel: "noopener", id: "open-scene", hidden: true }, "Open in 3D scene ↗");
  const downloads = el("div", { class: "row" },
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/timeseries?format=csv`, download: `${jobId}.csv` }, "CSV"),
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/timeseries?format=parquet`, download: `${jobId}.parquet` }, "Parquet"),
    el("a", { class: "button secondary", href: `/api/jobs/${jobId}/config`, download: `${jobId}-config.json` }, "Config"));
  const notice = el("div", { class: "notice", id: "job-notice", hidden: !job.reason });
  const showReason = (reason, state) => {
    const offer = state === "interrupted" ? [" ", el("button", { class: "secondary", id: "rerun-interrupted", onclick: rerun }, "Re-run it")] : [];
    notice.replaceChildren(reason.replace(/; POST \/api\/jobs\/\S+\/rerun runs it again/, ""), ...offer);
    notice.hidden = !reason;
  };
  showReason(job.reason, job.status);
  const setButtons = (state) => {
    const over = ended.includes(state);
    cancel.hidden = over; rerunButton.hidden = !over; deleteButton.hidden = !over;
  };
  setButtons(job.status);
  const axisPicker = el("select", { id: "force-axis", "aria-label": "force axis" }, AXIS_NAMES.map((n, i) => el("option", { value: i }, n)));
  const navigated = cfg.navigation && cfg.navigation.kind === "acoustic";
  const grid = el("div", { class: "grid plots", id: "plots" }, [...PLOTS, ...(navigated ? NAVIGATION_PLOTS : []), ...(actuated(cfg) ? ACTUATOR_PLOTS : [])].map(plotCard));
  const summary = el("section", { class: "card" }, el("h2", {}, "Measures"), el("p", { class: "hint" }, "Shown when the job ends."));
  const forces = el("section", { class: "card", id: "forces-card" }, el("h2", {}, "Forces in context"), el("p", { class: "hint" }, "Shown when the job ends."));
  const smoothness = el("section", { class: "card", id: "smoothness-card" }, el("h2", {}, "Smoothness of τ"), el("p", { class: "hint" }, "Shown when the job ends."));
  const figures = el("section", { class: "card", id: "figures" }, el("h2", {}, "Figures"), el("p", { class: "hint" }, "Rendered when the job ends."));
  const events = el("section", { class: "card" }, el("h2", {}, "Events"), el("p", { class: "hint" }, "–"));
  const subtitle = el("p", { class: "sub" });
  const lineageLine = el("div");
  const records = el("div", { class: "grid two", style: "margin-bottom:18px" });
  const verdict = el("div", { id: "verdict-slot" });
  const header = el("div", { class: "row" }, el("h1", {}, "Job ", el("span", { class: "mono", title: jobId }, shortId(jobId))), status, bar, el("div", { class: "spacer" }), sceneLink, rerunButton, deleteButton, cancel);

  /** The header, the lineage and the values in force, from the job's current state. */
  function showRecord(j) {
    const now = inForce(cfg, j.edits);
    const edited = (j.edits || []).some((e) => Object.keys(e.overrides).some((f) => f.startsWith("allocator.")));
    subtitle.textContent = `${cfg.name} · ${j.controller} · ${j.solver} · ${cfg.duration} s · ${now.allocator.trigger === "range" ? `transition on entering the signal range, ${now.allocator.signal_range} m` : `k_T1 = ${now.allocator.k_T1}, k_T2 = ${now.allocator.k_T2}`}${edited ? " (in force now)" : ""} (prescribed transition ${num(j.prescribed_transition_s)} s)${sea(now)}`;
    lineageLine.replaceChildren(lineage(j));
    const editsNode = editsCard(cfg, j.edits || [], fields, !ended.includes(j.status));
    editsNode.hidden = !(j.edits || []).length && ended.includes(j.status);
    const old = records.querySelector("#edits-card");
    if (old) old.replaceWith(editsNode); else records.prepend(editsNode);
    records.hidden = editsNode.hidden && !records.querySelector("#live-edit");
    compiling.hidden = !(j.status === "running" && j.compiling);
    if (!compiling.hidden) {
      compiling.replaceChildren(el("div", {}, jobState(j)), progressBar(j.compiling.total ? j.compiling.built / j.compiling.total : 0));
    }
  }
  showRecord(job);
  if (!ended.includes(job.status)) records.append(liveEditPanel(jobId, inForce(cfg, job.edits), fields));
  view.append(header, verdict, subtitle, lineageLine, notice, compiling, records,
    el("div", { class: "row toolbar" }, el("div", { class: "legend-phases" }, el("span", { class: "s" }, "search"), el("span", { class: "t" }, "transition"), el("span", { class: "d" }, "docking")),
      el("div", { class: "spacer" }), el("label", { class: "hint", for: "force-axis" }, "force axis "), axisPicker, downloads),
    grid,
    el("div", { class: "grid two", style: "margin-top:18px" }, summary, forces),
    el("div", { style: "margin-top:18px" }, smoothness),
    el("div", { style: "margin-top:18px" }, events),
    el("div", { style: "margin-top:18px" }, figures));

  sceneUrl(jobId).then((url) => { if (url) { sceneLink.href = url; sceneLink.hidden = false; } }).catch(() => {});
  const charts = new JobCharts(grid, axisPicker, cfg, job.solver);
  const series = new Series(cfg);
  axisPicker.addEventListener("change", () => charts.draw(series));

  async function showEnded(final) {
    status.replaceChildren(badge(final.status));
    const latest = await api(`/api/jobs/${jobId}`);
    job = latest;
    bar.replaceChildren(progressBar(final.status === "succeeded" ? 1 : latest.progress));
    setButtons(final.status);
    showRecord(latest);
    records.querySelector("#live-edit")?.remove();
    showReason(final.reason || "", final.status);
    const table = await api(`/api/jobs/${jobId}/timeseries?format=json&every=${Math.max(1, Math.ceil(cfg.duration / cfg.T / MAX_POINTS))}`).catch(() => null);
    if (table) {
      series.load(table);
      Object.assign(series.actLimits, (final.metrics && final.metrics.actuator_limits) || {});
      charts.draw(series);
    }
    if (final.metrics) summary.replaceChildren(el("h2", {}, "Measures"), metricsList(final.metrics));
    const box = verdictBox(final.metrics);
    verdict.replaceChildren(...(box ? [box] : []));
    if (series.t.length) forces.replaceChildren(el("h2", {}, "Forces in context"), forcesTable(series, cfg, final.metrics));
    if (final.metrics) smoothness.replaceChildren(el("h2", {}, "Smoothness of τ"), smoothnessTable(final.metrics, cfg));
    const ev = await api(`/api/jobs/${jobId}/events`);
    events.replaceChildren(el("h2", {}, `Events (${ev.count})`), ev.count ? eventsTable(ev.data, await eventMeanings()) : el("p", { class: "hint" }, "None."));
    await showFigures();
  }

  // Figures render after the job ends, one by one: poll until none has come for a while.
  async function showFigures() {
    let count = -1;
    let quiet = 0;
    while (!signal.aborted) {
      const names = (await api(`/api/jobs/${jobId}/figures`)).data;
      const rendering = job.figures && quiet < FIGURE_QUIET_POLLS;
      if (names.length !== count) {
        count = names.length;
        quiet = 0;
        figures.replaceChildren(el("h2", {}, "Figures"), ...(names.length
          ? [el("p", { class: "hint" }, "Each at its own size; click one to see it whole."), el("div", { class: "figures" }, names.map((n) => figureCard(jobId, n)))]
          : [el("p", { class: "hint", id: "no-figures" }, job.figures ? "Rendering…" : "No figures for this job (it was run without them).")]));
      } else {
        quiet += 1;
      }
      if (!rendering) {
        if (!names.length && job.figures) figures.replaceChildren(el("h2", {}, "Figures"), el("p", { class: "hint", id: "no-figures" }, "No figure was rendered for this job."));
        return;
      }
      await new Promise((resolve) => setTimeout(resolve, FIGURE_POLL_MS));
    }
  }

  if (ended.includes(job.status)) {
    await showEnded({ status: job.status, reason: job.reason, metrics: job.metrics });
    return;
  }
  // While it runs: its state (compiling, the edits in force) every second, its frames as they come.
  let framed = false;
  const poll = setInterval(async () => {
    const latest = await api(`/api/jobs/${jobId}`).catch(() => null);
    if (latest && !ended.includes(latest.status)) showRecord(framed ? { ...latest, compiling: null } : latest);
  }, STATE_POLL_MS);
  let drawing = null; // nine charts redrawn at most every LIVE_DRAW_MS, not on every frame: the page stays responsive
  const close = streamJob(jobId, {
    onFrame: (frame) => {
      if (!framed) status.replaceChildren(badge("running"));
      framed = true;
      compiling.hidden = true;
      series.push(frame);
      drawing = drawing || setTimeout(() => {
        drawing = null;
        bar.replaceChildren(progressBar(Math.min(1, series.t[series.t.length - 1] / cfg.duration)));
        charts.draw(series);
      }, LIVE_DRAW_MS);
    },
    onFinal: (final) => { clearInterval(poll); clearTimeout(drawing); showEnded(final); },
  });
  signal.addEventListener("abort", () => { clearInterval(poll); clearTimeout(drawing); close(); });
}

/** A figure at its own size, one pixel per pixel (web/css/style.css: never wider than the page), in a
 * card as wide as it; opened whole on click. */
function figureCard(jobId, name) {
  const src = `/api/jobs/${jobId}/figures/${name}.png`;
  const img = el("img", { src, alt: name });
  return el("figure", {}, el("a", { href: src, title: "Click to enlarge", onclick: (e) => { e.preventDefault(); lightbox(src, name); } }, img), el("figcaption", {}, name));
}
