// The dashboard's router: #/ jobs, #/jobs/ID, #/compare, #/comparisons/ID, #/sweep, #/sweeps/ID.

import { ApiError, sceneUrl } from "./api.js";
import { el } from "./format.js";
import { compareFormPage, comparisonPage } from "./pages/compare.js";
import { jobPage } from "./pages/job.js";
import { jobsPage } from "./pages/jobs.js";
import { sweepFormPage, sweepPage } from "./pages/sweep.js";

const ROUTES = [
  [/^#\/jobs\/([^/]+)$/, jobPage, "jobs"],
  [/^#\/compare(?:\?preset=([^&]+))?$/, compareFormPage, "compare"],
  [/^#\/comparisons\/([^/]+)$/, comparisonPage, "compare"],
  [/^#\/sweep$/, sweepFormPage, "sweep"],
  [/^#\/sweeps\/([^/]+)$/, sweepPage, "sweep"],
  [/^(#\/?)?$/, jobsPage, "jobs"],
];

function notFoundPage(view) {
  view.append(el("h1", {}, "Page not found"),
    el("div", { class: "notice", id: "not-found" }, `Nothing lives at ${location.hash}. `, el("a", { href: "#/" }, "Back to the jobs")));
}

let current = null;

async function render() {
  current?.abort();
  current = new AbortController();
  const view = document.getElementById("view");
  view.replaceChildren();
  const hash = location.hash;
  const [pattern, page, nav] = ROUTES.find(([re]) => re.test(hash)) || [/.*/, notFoundPage, null];
  document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === nav));
  try {
    await page(view, current.signal, ...(hash.match(pattern) || []).slice(1).map((p) => (p === undefined ? undefined : decodeURIComponent(p))));
  } catch (err) {
    if (err instanceof ApiError && err.status === 404) {
      view.replaceChildren(el("h1", {}, "Not found"), el("div", { class: "notice", id: "not-found" }, `${err.message}. `, el("a", { href: "#/" }, "Back to the jobs")));
      return;
    }
    view.append(el("div", { class: "notice" }, `Could not load this page: ${err.message}`));
  }
}

window.addEventListener("hashchange", render);
render();
sceneUrl(null).then((url) => {
  const link = document.getElementById("scene-link");
  if (url) { link.href = url; link.hidden = false; }
}).catch(() => {});
