// Small text helpers shared by the pages.

/** An HTML element from a tag, attributes and children (strings are text, never HTML). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else if (key === "class") node.className = value;
    else node.setAttribute(key, value === true ? "" : value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

export function num(value, digits = 3) {
  if (value === null || value === undefined) return "–";
  if (typeof value !== "number") return String(value);
  if (value !== 0 && (Math.abs(value) >= 1e5 || Math.abs(value) < 1e-3)) return value.toExponential(2);
  return Number(value.toPrecision(digits + 1)).toString();
}

export function ago(iso) {
  if (!iso) return "–";
  const s = (Date.now() - new Date(iso).getTime()) / 1000;
  if (s < 60) return `${Math.max(0, Math.round(s))} s ago`;
  if (s < 3600) return `${Math.round(s / 60)} min ago`;
  return new Date(iso).toLocaleString();
}

export function badge(status) {
  return el("span", { class: `badge ${status}` }, status);
}

export function progressBar(fraction) {
  return el("div", { class: "progress", title: `${Math.round(fraction * 100)} %` },
    el("div", { style: `width:${(fraction * 100).toFixed(1)}%` }));
}

export const shortId = (id) => id.slice(0, 8);

/** What a job is doing, in words: building its native code before its first sample (a
 * configuration's first run in a worker, JobPublic.compiling), or how far it ran. */
export function jobState(job) {
  if (job.status === "running" && job.compiling) {
    return `compiling native code for this configuration (first run only): ${job.compiling.built} of ${job.compiling.total} libraries ready`;
  }
  if (job.status === "running") return `${Math.round(job.progress * 100)} %`;
  return "";
}
