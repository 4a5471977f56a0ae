// A running job's live-edit panel: the fields the 3D scene's panel edits (app/scene/fields.py
// FOLDERS, with k_T1/k_T2 and the disturbance amplitude), each sent on change as
// POST /api/jobs/{id}/updates. The server applies its rules (app/control/live.py: what a running
// job can take, what needs a restart) and its reply or refusal is shown; a refused value goes back
// to the one the job keeps.

import { api, ApiError } from "./api.js";
import { isAngle, parse, shown } from "./form.js";
import { el } from "./format.js";

const SWITCHING = ["allocator.k_T1", "allocator.k_T2"];
const INPUT_BOUNDS = ["pmpc.u_min", "pmpc.u_max"];
const FOLDERS = [
  ["Switching (k_T1 ≤ k_T2, not yet passed)", (f) => SWITCHING.includes(f)],
  ["PMPC", (f) => f.startsWith("pmpc.") && !INPUT_BOUNDS.includes(f)],
  ["Input bounds", (f) => INPUT_BOUNDS.includes(f)],
  ["Attitude bounds (deg)", (f) => f.startsWith("constraints.search.") || f.startsWith("constraints.docking.")],
  ["FTTSMC", (f) => f.startsWith("fttsmc.")],
  ["Observer", (f) => /^observer\.(a|b|m|n|mu1|mu2|neurons)$/.test(f)],
  ["Disturbance", (f) => f === "disturbance.amplitude"],
];

/** The value at a dotted field of a nested config. */
export function valueAt(config, field) {
  return field.split(".").reduce((node, part) => (node === undefined || node === null ? undefined : node[part]), config);
}

/** The job's config with its edit schedule applied: the values in force after the last edit. */
export function inForce(config, edits) {
  const out = structuredClone(config);
  for (const edit of edits || []) {
    for (const [field, value] of Object.entries(edit.overrides)) {
      const parts = field.split(".");
      const node = parts.slice(0, -1).reduce((n, p) => n[p], out);
      const old = node[parts[parts.length - 1]];
      node[parts[parts.length - 1]] = Array.isArray(old) && !Array.isArray(value) ? old.map(() => value) : value;
    }
  }
  return out;
}

function describe(reply, overrides) {
  const what = Object.keys(overrides).join(", ");
  if (reply.sent) return { ok: true, text: `${what}: sent; the job takes it at or before sample ${reply.k_next} (recorded as a config_updated event)` };
  return { ok: false, text: `${what}: refused, ${reply.restart.join(", ")} cannot change mid-run (cancel and re-run with it); nothing was sent` };
}

/** The panel for a running job; ``fields``: a preset's field list (units, bounds, descriptions). */
export function liveEditPanel(jobId, config, fields) {
  const replies = el("ul", { class: "replies", id: "live-replies" });
  const kept = new Map();
  const say = ({ ok, text }) => {
    replies.prepend(el("li", { class: ok ? "ok" : "refused" }, el("span", { class: "hint" }, new Date().toLocaleTimeString(), " "), text));
  };
  async function send(entry, input) {
    const overrides = { [entry.field]: parse(entry, input.value) };
    input.disabled = true;
    try {
      const reply = await api(`/api/jobs/${jobId}/updates`, { method: "POST", json: { overrides } });
      const said = describe(reply, overrides);
      say(said);
      if (said.ok) kept.set(entry.field, input.value); else input.value = kept.get(entry.field);
    } catch (err) {
      const message = err instanceof ApiError ? Object.entries(err.fieldErrors()).map(([f, m]) => (f ? `${f}: ${m}` : m)).join("; ") : String(err);
      say({ ok: false, text: `${entry.field}: refused, ${message}` });
      input.value = kept.get(entry.field);
    } finally {
      input.disabled = false;
    }
  }
  const folders = FOLDERS.map(([title, wanted]) => {
    const chosen = fields.filter((f) => wanted(f.field));
    if (!chosen.length) return null;
    return el("details", { class: "fieldset", open: title.startsWith("Switching") },
      el("summary", {}, title, " ", el("small", { class: "hint" }, `(${chosen.length})`)),
      el("div", { class: "fields" }, chosen.map((f) => {
        const entry = { ...f, value: valueAt(config, f.field) };
        const id = `live-${f.field.replaceAll(".", "-")}`;
        const input = f.choices
          ? el("select", { id }, f.choices.map((c) => el("option", { value: c, selected: c === entry.value }, c)))
          : el("input", { id, type: f.type === "array" || entry.value === null ? "text" : "number", step: "any", value: shown(entry, entry.value) });
        kept.set(f.field, input.value);
        input.addEventListener("change", () => send(entry, input));
        const unit = isAngle(f) ? "deg" : (f.unit && f.unit !== "-" ? f.unit : "");
        return el("div", { class: "field", "data-field": f.field, title: f.description || "" },
          el("label", { for: id }, f.field.split(".").slice(-2).join("."), unit ? el("span", { class: "hint" }, ` (${unit})`) : ""), input);
      })));
  });
  return el("section", { class: "card", id: "live-edit" }, el("h2", {}, "Live edits"),
    el("p", { class: "hint" }, "The fields of the 3D scene's panel, with the same rules: gains, weights, bounds, the disturbance and a k_T1/k_T2 not yet passed apply from the next samples; the rest answers that a restart is needed. Press Enter or leave a box to send it."),
    folders, el("h3", {}, "Replies"), replies);
}
