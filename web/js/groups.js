// The comparisons or sweeps run before (GET /api/comparisons, GET /api/sweeps): newest first, with
// their status and scenario; each opens its page.

import { api, ApiError } from "./api.js";
import { ago, badge, el, shortId } from "./format.js";

const PAGE = 20;
const KINDS = {
  comparisons: { title: "Past comparisons", route: "comparisons", what: (g) => (g.controllers || []).join(", ") },
  sweeps: { title: "Past sweeps", route: "sweeps", what: (g) => `${g.mode === "grid" ? "grid" : "Monte Carlo"} over ${(g.fields || []).join(", ")}` },
};

/** A card listing past comparisons or sweeps (``kind``: "comparisons" or "sweeps"). */
export async function pastGroups(kind) {
  const { title, route, what } = KINDS[kind];
  const card = el("section", { class: "card", id: `past-${kind}`, style: "margin-top:18px" }, el("h2", {}, title));
  let list;
  try {
    list = await api(`/api/${kind}?limit=${PAGE}`);
  } catch (err) {
    if (!(err instanceof ApiError)) throw err;
    card.append(el("p", { class: "hint" }, `This server does not list past ${kind} (${err.message}).`));
    return card;
  }
  if (!list.data.length) {
    card.append(el("p", { class: "hint" }, `None yet.`));
    return card;
  }
  card.append(el("div", { class: "table-wrap" }, el("table", {},
    el("thead", {}, el("tr", {}, ["Id", "Scenario", "What", "Status", "Done", "Created"].map((h) => el("th", { class: h === "Done" ? "num" : null }, h)))),
    el("tbody", {}, list.data.map((g) => el("tr", { class: "clickable", "data-group": g.id, onclick: () => { location.hash = `#/${route}/${g.id}`; } },
      el("td", {}, el("a", { href: `#/${route}/${shortId(g.id)}`, class: "mono" }, shortId(g.id))),
      el("td", {}, g.scenario), el("td", {}, what(g)), el("td", {}, badge(g.status)),
      el("td", { class: "num" }, `${g.done} of ${g.count}`), el("td", {}, ago(g.created_at))))))));
  if (list.count > list.data.length) card.append(el("p", { class: "hint" }, `The newest ${list.data.length} of ${list.count}.`));
  return card;
}
