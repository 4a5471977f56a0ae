// The new-run form, built from a preset's field list (GET /api/presets/{name}: every leaf of the
// config tree with its value, unit, bounds, choices and description). Only changed fields are sent,
// as dotted overrides; the server's validation messages are shown beside the fields they name.
// Angles (unit rad) are shown and typed in degrees and sent as "<number>deg", which the config
// validation reads (app/config/units.py): stored in radians, never converted here.

import { DEG } from "./charts.js";
import { el, num } from "./format.js";

/** Whether a field holds angles (shown in degrees). */
export const isAngle = (f) => f.unit === "rad";

/** An angle (rad) in degrees as a person reads it: -5, not -5.000000000000001. */
export const degrees = (radians) => Number((radians * DEG).toPrecision(10));

const GROUP_TITLES = {
  "": "Run", solver: "Solver", allocator: "Switching (k_T1, k_T2)", pmpc: "PMPC (kinematics)",
  constraints: "Attitude bounds", fttsmc: "FTTSMC (dynamics)", observer: "Disturbance observer",
  disturbance: "Disturbance", trajectory: "Trajectory", initial: "Initial state", vehicle: "Vehicle",
  smc: "MPC-SMC baseline", nmpc: "MPC baseline", metrics: "Measures",
};
const OPEN = new Set(["", "allocator"]);
const HIDDEN = new Set(["name", "description"]);

function boundsText(f) {
  const scale = (v) => (v === null || v === undefined || !isAngle(f) ? v : degrees(v));
  const lo = scale(f.minimum ?? f.exclusive_minimum);
  const hi = scale(f.maximum ?? f.exclusive_maximum);
  const left = f.minimum !== null && f.minimum !== undefined ? "[" : "(";
  const right = f.maximum !== null && f.maximum !== undefined ? "]" : ")";
  if (lo === null && hi === null) return "";
  return `${left}${lo === null || lo === undefined ? "−∞" : num(lo)}, ${hi === null || hi === undefined ? "∞" : num(hi)}${right}`;
}

/** A config value as the form shows it (angles in degrees). */
export function shown(field, value) {
  const one = (v) => (isAngle(field) && typeof v === "number" ? degrees(v) : v);
  if (Array.isArray(value)) return value.map((v) => (isAngle(field) ? String(one(v)) : num(v, 4))).join(", ");
  if (value === null) return "";
  return String(one(value));
}

/** What the form's text means as a config value (angles as "<number>deg" strings). */
export function parse(field, text) {
  const t = text.trim();
  if (t === "" && field.value === null) return null;
  const angle = (part) => (/^[-+.\d]/.test(part) ? `${part}deg` : part);
  if (field.type === "array") { // one value for every entry is given as a scalar (the server broadcasts it)
    const list = t.split(/[,\s]+/).filter(Boolean).map(isAngle(field) ? angle : Number);
    return list.length === 1 ? list[0] : list;
  }
  if (isAngle(field)) return t === "" ? "" : angle(t);
  if (field.type === "number" || field.type === "integer") return t === "" ? NaN : Number(t);
  if (field.type === "boolean") return t === "true";
  return t;
}

/** One input per field; ``fieldFor(name)`` finds it to show an error. */
export class RunForm {
  constructor(preset, { onSubmit }) {
    this.preset = preset;
    this.inputs = new Map();
    this.node = el("form", { class: "run-form", novalidate: true, onsubmit: (e) => { e.preventDefault(); onSubmit(this); } });
    this.topError = el("div", { class: "form-error", role: "alert" });
    this.node.append(this.topError);
    const groups = new Map();
    for (const f of preset.fields) {
      if (HIDDEN.has(f.field)) continue;
      const parts = f.field.split(".");
      const group = parts.length > 1 ? parts[0] : "";
      if (!groups.has(group)) groups.set(group, []);
      groups.get(group).push(f);
    }
    for (const [group, fields] of groups) {
      const box = el("div", { class: "fields" }, fields.map((f) => this.fieldNode(f, group)));
      this.node.append(el("details", { class: "fieldset", open: OPEN.has(group) },
        el("summary", {}, GROUP_TITLES[group] || group, " ", el("small", { class: "hint" }, `(${fields.length})`)), box));
    }
  }

  fieldNode(f, group) {
    const id = `f-${f.field.replaceAll(".", "-")}`;
    let input;
    if (f.choices) {
      input = el("select", { id, name: f.field }, f.choices.map((c) => el("option", { value: c, selected: c === f.value }, c)));
    } else if (f.type === "number" || f.type === "integer") {
      input = el("input", { id, name: f.field, type: "number", step: f.type === "integer" ? "1" : "any", value: shown(f, f.value) });
    } else {
      input = el("input", { id, name: f.field, type: "text", value: shown(f, f.value), placeholder: f.value === null ? "none" : "" });
    }
    const unit = isAngle(f) ? "deg" : (f.unit && f.unit !== "-" ? f.unit : "");
    const label = group ? f.field.slice(group.length + 1) : f.field;
    const hint = [boundsText(f), f.length ? `${f.length} values` : ""].filter(Boolean).join(" · ");
    const error = el("div", { class: "error" });
    const node = el("div", { class: "field", "data-field": f.field, title: f.description || "" },
      el("label", { for: id }, label, unit ? el("span", { class: "hint" }, ` (${unit})`) : ""),
      input,
      el("div", { class: "hint" }, [hint, f.description].filter(Boolean).join(" — ")),
      error);
    input.addEventListener("input", () => node.classList.toggle("changed", input.value !== shown(f, f.value)));
    this.inputs.set(f.field, { field: f, input, node, error });
    return node;
  }

  /** Dotted overrides of the fields the user changed. */
  overrides() {
    const out = {};
    for (const [name, { field, input }] of this.inputs) {
      if (input.value !== shown(field, field.value)) out[name] = parse(field, input.value);
    }
    return out;
  }

  set(name, value) {
    const entry = this.inputs.get(name);
    if (!entry) return;
    entry.input.value = shown(entry.field, value);
    entry.node.classList.toggle("changed", entry.input.value !== shown(entry.field, entry.field.value));
  }

  /** Show the server's messages: each beside its field, the rest on top. */
  showErrors(errors) {
    this.clearErrors();
    const rest = [];
    for (const [field, message] of Object.entries(errors)) {
      const entry = this.inputs.get(field) || this.inputs.get(field.split(".").slice(0, -1).join("."));
      if (!entry) { rest.push(field ? `${field}: ${message}` : message); continue; }
      entry.node.classList.add("invalid");
      entry.error.textContent = message;
      entry.node.closest("details").open = true;
    }
    this.topError.textContent = rest.join("; ");
  }

  clearErrors() {
    this.topError.textContent = "";
    for (const { node, error } of this.inputs.values()) { node.classList.remove("invalid"); error.textContent = ""; }
  }
}
