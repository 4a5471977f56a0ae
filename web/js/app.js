// The dashboard's router: #/ jobs, #/jobs/ID, #/compare, #/comparisons/ID, #/sweep, #/sweeps/ID.

import { sceneUrl } from "./api.js";
import { el } from "./format.js";
import { compareFormPage, comparisonPage } from "./pages/compare.js";
import { jobPage } from "./pages/job.js";
import { jobsPage } from "./pages/jobs.js";
import { sweepFormPage, sweepPage } from "./pages/sweep.js";

const ROUTES = [
  [/^#\/jobs\/([0-9a-f]+)$/, jobPage, "jobs"],
  [/^#\/compare$/, compareFormPage, "compare"],
  [/^#\/comparisons\/([0-9a-f]+)$/, comparisonPage, "compare"],
  [/^#\/sweep$/, sweepFormPage, "sweep"],
  [/^#\/sweeps\/([0-9a-f]+)$/, sweepPage, "sweep"],
  [/^(#\/?)?$/, jobsPage, "jobs"],
];

let current = null;

async function render() {
  current?.abort();
  current = new AbortController();
  const view = document.getElementById("view");
  view.replaceChildren();
  const hash = location.hash;
  const [pattern, page, nav] = ROUTES.find(([re]) => re.test(hash)) || ROUTES[ROUTES.length - 1];
  document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === nav));
  try {
    await page(view, current.signal, ...(hash.match(pattern) || []).slice(1));
  } catch (err) {
    view.append(el("div", { class: "notice" }, `Could not load this page: ${err.message}`));
  }
}

window.addEventListener("hashchange", render);
render();
sceneUrl(null).then((url) => {
  const link = document.getElementById("scene-link");
  if (url) { link.href = url; link.hidden = false; }
}).catch(() => {});
