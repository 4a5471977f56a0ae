// The home page: the job list (live status and progress) beside the new-run form.

import { api, ApiError } from "../api.js";
import { RunForm } from "../form.js";
import { ago, badge, el, num, progressBar, shortId } from "../format.js";

const POLL_MS = 1000;

const PAGE = 20;

function jobRow(job) {
  const m = job.metrics || {};
  const group = job.comparison_id ? "comparison" : job.sweep_id ? "sweep" : null;
  const groupLink = group && el("a", { href: `#/${group === "comparison" ? "comparisons" : "sweeps"}/${job.comparison_id || job.sweep_id}`, onclick: (e) => e.stopPropagation() }, `in a ${group}`);
  return el("tr", { class: "clickable", "data-job": job.id, onclick: () => { location.hash = `#/jobs/${job.id}`; } },
    el("td", {}, el("a", { href: `#/jobs/${job.id}`, class: "mono" }, shortId(job.id)), el("div", { class: "hint" }, job.scenario)),
    el("td", {}, job.controller, el("div", { class: "hint" }, job.solver, group ? " · " : "", groupLink, job.rerun_of ? " · a re-run" : "")),
    el("td", { class: "reason" }, badge(job.status), job.status === "running" ? progressBar(job.progress) : null,
      job.reason && job.status !== "succeeded" ? el("div", { class: "hint", title: job.reason }, job.reason) : null),
    el("td", { class: "num hide-narrow" }, num(m.settling_time_s)),
    el("td", { class: "num hide-narrow" }, num(m.final_error_m)),
    el("td", { class: "hide-narrow" }, ago(job.created_at)));
}

export async function jobsPage(view, signal) {
  const tbody = el("tbody", {}, el("tr", {}, el("td", { colspan: 6, class: "empty" }, "Loading…")));
  const count = el("span", { class: "hint" });
  const grouped = el("input", { type: "checkbox", id: "show-grouped" });
  const prev = el("button", { class: "secondary", id: "jobs-prev", type: "button" }, "← Newer");
  const next = el("button", { class: "secondary", id: "jobs-next", type: "button" }, "Older →");
  const pageInfo = el("span", { class: "hint" });
  const list = el("section", { class: "card" },
    el("div", { class: "row" }, el("h2", {}, "Jobs"), count, el("div", { class: "spacer" }),
      el("label", { class: "hint", title: "The jobs that comparisons and sweeps ran" }, grouped, " include comparison and sweep jobs")),
    el("div", { class: "table-wrap" }, el("table", { id: "jobs" },
      el("thead", {}, el("tr", {}, el("th", {}, "Job"), el("th", {}, "Controller"), el("th", {}, "Status"),
        el("th", { class: "num hide-narrow" }, "Settling (s)"), el("th", { class: "num hide-narrow" }, "Final error (m)"), el("th", { class: "hide-narrow" }, "Created"))),
      tbody)),
    el("div", { class: "pager" }, pageInfo, prev, next));
  const formCard = el("section", { class: "card", id: "new-run" }, el("h2", {}, "New run"));
  view.append(el("h1", {}, "Simulation jobs"),
    el("p", { class: "sub" }, "Runs of the PMPC-FTTSMC controller and its baselines on the REMUS model. Click a job for live plots, figures and downloads."),
    el("div", { class: "grid two" }, list, formCard));

  const presets = (await api("/api/presets")).data;
  const picker = el("select", { id: "preset" }, presets.map((p) => el("option", { value: p.name }, p.name)));
  const description = el("p", { class: "hint" });
  const holder = el("div");
  const submit = el("button", { type: "submit", form: "run-form", id: "submit-run" }, "Run");
  formCard.append(el("div", { class: "field" }, el("label", { for: "preset" }, "Preset"), picker), description, holder,
    el("div", { class: "row" },
      el("label", { class: "checks" }, el("input", { type: "checkbox", id: "figures", checked: true }), "render PNG figures"),
      el("label", { class: "checks", title: "Hold the run to real time, to watch it and edit it mid-run" },
        el("input", { type: "checkbox", id: "realtime" }), "real time"),
      el("div", { class: "spacer" }), submit));

  let form = null;
  async function loadPreset(name) {
    const preset = await api(`/api/presets/${name}`);
    description.textContent = preset.description;
    form = new RunForm(preset, { onSubmit: send });
    form.node.id = "run-form";
    holder.replaceChildren(form.node);
  }
  async function send(f) {
    f.clearErrors();
    submit.disabled = true;
    try {
      const pace = document.getElementById("realtime").checked ? 1 : null;
      const job = await api("/api/jobs", { method: "POST", json: { preset: picker.value, overrides: f.overrides(), figures: document.getElementById("figures").checked, pace } });
      location.hash = `#/jobs/${job.id}`;
    } catch (err) {
      if (err instanceof ApiError) f.showErrors(err.fieldErrors()); else throw err;
    } finally {
      submit.disabled = false;
    }
  }
  picker.addEventListener("change", () => loadPreset(picker.value));
  picker.value = presets.some((p) => p.name === "case2") ? "case2" : presets[0].name;
  await loadPreset(picker.value);

  let offset = 0;
  async function refresh() {
    const jobs = await api(`/api/jobs?limit=${PAGE}&offset=${offset}&standalone=${!grouped.checked}`);
    if (offset > 0 && offset >= jobs.count) { offset = Math.max(0, offset - PAGE); return refresh(); }
    count.textContent = `${jobs.count} in all`;
    pageInfo.textContent = jobs.count > PAGE ? `${offset + 1}–${Math.min(offset + PAGE, jobs.count)} of ${jobs.count}` : "";
    prev.disabled = offset === 0;
    next.disabled = offset + PAGE >= jobs.count;
    prev.hidden = next.hidden = jobs.count <= PAGE;
    tbody.replaceChildren(...(jobs.data.length ? jobs.data.map(jobRow)
      : [el("tr", {}, el("td", { colspan: 6, class: "empty" }, "No jobs yet: start one with the form."))]));
  }
  prev.addEventListener("click", () => { offset = Math.max(0, offset - PAGE); refresh(); });
  next.addEventListener("click", () => { offset += PAGE; refresh(); });
  grouped.addEventListener("change", () => { offset = 0; refresh(); });
  await refresh();
  const timer = setInterval(() => refresh().catch(() => {}), POLL_MS);
  signal.addEventListener("abort", () => clearInterval(timer));
}
