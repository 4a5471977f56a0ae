"""The dashboard in Debian's chromium: inline validation, live charts that rescale during a paced run,
a case2 run to the end with its plots, a narrow jobs list, "not found" for an unknown job, a
comparison beside the paper's numbers, and a Monte Carlo sweep."""

from __future__ import annotations

import time
from urllib.parse import urlparse

import httpx
import pytest

from tests.support import assert_not_blank, wait_until

pytestmark = pytest.mark.timeout(240)


def test_new_run_form_shows_server_validation_inline(app, page, shots):
    page.goto(app.base + "/")
    page.locator("#f-duration").wait_for(timeout=20_000)
    page.fill("#f-duration", "-1")
    page.click("details:has(#f-pmpc-Np) > summary")
    page.fill("#f-pmpc-Np", "500")
    page.click("#submit-run")
    error = page.locator('.field[data-field="duration"] .error')
    error.wait_for(timeout=10_000)
    assert "greater than 0" in error.inner_text(), error.inner_text()
    assert page.locator('.field[data-field="pmpc.Np"].invalid').count() == 1, "pmpc.Np is marked invalid too"
    assert "200" in page.locator('.field[data-field="pmpc.Np"]').inner_text(), "bounds are shown"
    page.screenshot(path=shots / "dashboard-validation.png", full_page=True)
    assert_not_blank(shots / "dashboard-validation.png")


def test_case2_runs_to_the_end_with_plots(app, page, shots):
    page.goto(app.base + "/")
    page.locator("#f-duration").wait_for(timeout=20_000)
    page.fill("#f-duration", "2")
    page.click("#submit-run")
    page.wait_for_url("**/#/jobs/*", timeout=10_000)
    job_id = page.url.rsplit("/", 1)[-1]
    page.locator(".badge.succeeded").first.wait_for(timeout=120_000)
    page.locator("#metrics").wait_for(timeout=30_000)
    page.locator("#figures img").first.wait_for(timeout=30_000)
    traces = page.locator("#plots .js-plotly-plot .scatterlayer .trace").count()
    assert page.locator("#plots .js-plotly-plot .main-svg").count() >= 6, "six plotly charts"
    assert traces >= 10, f"only {traces} plotted traces"
    timed = page.evaluate(
        "() => document.querySelector('#plot-solve').data.map((d) => d.y.filter((v) => v > 0).length)"
    )
    assert timed[1] >= 100, f"SMPC's solve times are drawn on most of the 200 samples: {timed}"
    assert app.get(f"/api/jobs/{job_id}")["status"] == "succeeded"
    assert page.locator("#open-scene").get_attribute("href").endswith(f"?job={job_id}")
    page.wait_for_timeout(500)
    page.screenshot(path=shots / "dashboard-job.png", full_page=True)
    assert_not_blank(shots / "dashboard-job.png")
    page.goto(app.base + "/")
    page.locator(f'#jobs tr[data-job="{job_id}"] .badge.succeeded').wait_for(timeout=10_000)
    page.screenshot(path=shots / "dashboard-jobs.png", full_page=True)
    assert page.errors == [], page.errors


CHART_RANGES = "() => [...document.querySelectorAll('#plots .js-plotly-plot')].map((n) => n._fullLayout.xaxis.range[1])"
JOB_CHARTS = 9  # web/js/pages/job.js PLOTS


def test_live_charts_rescale_during_a_paced_run(app, page, shots):
    """Every chart's x-range follows a run held to real time past 3 s: judged against the job's own
    progress, not the wall clock (a cold compile or a loaded machine delays the start, not the check)."""
    job = httpx.post(app.base + "/api/jobs", json={"preset": "case2", "pace": 1.0, "figures": False}, timeout=10).json()
    duration = app.get(f"/api/jobs/{job['id']}/config")["duration"]
    page.goto(app.base + f"/#/jobs/{job['id']}")
    page.locator("#plots .js-plotly-plot").first.wait_for(timeout=10_000)
    try:
        wait_until(lambda: app.get(f"/api/jobs/{job['id']}")["progress"] * duration >= 4.0, 120, "the run to pass 4 s")
        reached: list[float] = []
        deadline = time.monotonic() + 30.0  # the page has the frames by now: only its redraws are waited for
        while time.monotonic() < deadline:
            reached = page.evaluate(CHART_RANGES)
            if len(reached) == JOB_CHARTS and min(reached) > 3.0:
                break
            page.wait_for_timeout(100)
        assert len(reached) == JOB_CHARTS and min(reached) > 3.0, f"x-ranges end at {reached} with the run past 4 s"
        page.screenshot(path=shots / "dashboard-job-running.png", full_page=True)
        assert_not_blank(shots / "dashboard-job-running.png")
    finally:
        httpx.post(app.base + f"/api/jobs/{job['id']}/cancel", timeout=10)
    assert page.errors == [], page.errors


def test_unknown_job_says_not_found(app, page):
    for job_id in ("0123456789abcdef0123456789abcdef", "no-such-job"):
        page.goto(app.base + f"/#/jobs/{job_id}")
        notice = page.locator("#not-found")
        notice.wait_for(timeout=10_000)
        assert "no job" in notice.inner_text().lower(), notice.inner_text()
        assert page.locator("#jobs").count() == 0, "the job list is not shown instead"


@pytest.mark.parametrize("width", [1280, 420])
def test_jobs_list_fits_the_page(app, page, shots, width):
    page.set_viewport_size({"width": width, "height": 900})
    page.goto(app.base + "/")
    page.locator("#jobs tbody tr").first.wait_for(timeout=20_000)
    page.wait_for_timeout(300)
    overflow = page.evaluate("document.documentElement.scrollWidth - document.documentElement.clientWidth")
    assert overflow <= 0, f"the page is {overflow} px wider than the {width} px window"
    nav = page.locator(".topbar nav").bounding_box()
    assert nav is not None and nav["x"] + nav["width"] <= width, f"the nav leaves the window: {nav}"
    clipped = page.evaluate(
        "() => [...document.querySelectorAll('#jobs th')].filter((th) => th.offsetParent && th.scrollWidth > th.clientWidth).map((th) => th.textContent)"
    )
    assert clipped == [], f"clipped column headers: {clipped}"
    hidden = page.evaluate(
        "() => [...document.querySelectorAll('.table-wrap')].map((w) => w.scrollWidth - w.clientWidth)"
    )
    assert all(h <= 0 for h in hidden), f"a table is wider than its card by {hidden} px"
    page.screenshot(path=shots / f"dashboard-jobs-{width}.png", full_page=True)
    assert_not_blank(shots / f"dashboard-jobs-{width}.png")


def test_comparison_shows_metrics_beside_the_paper(app, page, shots):
    page.goto(app.base + "/#/compare")
    page.locator("#cmp-duration").wait_for(timeout=20_000)
    page.wait_for_function("() => document.querySelector('#cmp-duration').value !== ''")
    assert page.input_value("#cmp-duration") == "20", "the duration defaults to the preset's (case1: 20 s)"
    assert "ipopt" in page.locator("#cmp-solver").inner_text(), "the solver is a choice"
    ticked = page.eval_on_selector_all(".checks input:checked", "(boxes) => boxes.map((b) => b.value)")
    assert sorted(ticked) == ["mpc", "mpc-smc", "pmpc-fttsmc"], f"the paper's three controllers by default: {ticked}"
    assert "takes minutes" in page.inner_text("#cmp-mpc-note")
    page.uncheck(".checks input[value=mpc]")  # minutes of NLPs: this test is about the paper's numbers
    page.fill("#cmp-duration", "2")
    page.click("#start-comparison")
    page.wait_for_url("**/#/comparisons/*", timeout=10_000)
    page.locator("#comparison-table").wait_for(timeout=150_000)
    header = page.locator("#comparison-table thead").text_content()
    assert "pmpc-fttsmc" in header and "mpc-smc" in header, header
    assert "0.44" in page.locator("#paper-table").inner_text(), "the paper's settling time is shown"
    assert page.locator("#plot-compare .scatterlayer .trace").count() == 2, "one error curve per controller"
    comparison_id = page.url.rsplit("/", 1)[-1]
    replay = page.locator("#open-comparison-replay")
    replay.wait_for(timeout=10_000)
    assert replay.get_attribute("href") == f"{app.scene}/?comparison={comparison_id}"
    page.wait_for_timeout(500)
    page.screenshot(path=shots / "dashboard-comparison.png", full_page=True)
    assert_not_blank(shots / "dashboard-comparison.png")
    assert page.errors == [], page.errors


def test_case2_comparison_sets_no_case1_numbers_beside_it(app, page):
    page.goto(app.base + "/#/compare")
    page.locator("#cmp-duration").wait_for(timeout=20_000)
    page.select_option("#cmp-preset", "case2")
    page.wait_for_function("() => document.querySelector('#cmp-duration').value === '21'")
    page.uncheck(".checks input[value=mpc]")
    page.fill("#cmp-duration", "0.5")
    page.click("#start-comparison")
    page.wait_for_url("**/#/comparisons/*", timeout=10_000)
    page.locator("#paper-none").wait_for(timeout=150_000)
    assert page.locator("#paper-table").count() == 0, "no Case 1 numbers beside case2"
    assert "no numbers" in page.locator("#paper-none").inner_text()


def test_monte_carlo_sweep_over_a_vector_entry(app, page, shots):
    page.goto(app.base + "/#/sweep")
    page.locator(".sw-field").first.wait_for(timeout=20_000)
    options = page.locator(".sw-field option").all_inner_texts()
    assert "disturbance.amplitude[1] (N)" in options and "fttsmc.k1[0] (1/s)" in options, options[:20]
    page.select_option("#sw-mode", "monte_carlo")
    page.select_option(".sw-field", "disturbance.amplitude[1]")
    page.fill(".sw-low", "0")
    page.fill(".sw-high", "20")
    page.fill("#sw-samples", "3")
    page.fill("#sw-duration", "0.3")
    page.click("#start-sweep")
    page.wait_for_url("**/#/sweeps/*", timeout=10_000)
    page.wait_for_function("() => document.querySelector('.sub').textContent.endsWith('· done')", timeout=150_000)
    assert "Monte Carlo" in page.locator(".sub").inner_text()
    header = page.locator("#sweep-table thead").text_content().replace("\u200b", "")
    assert "disturbance.amplitude[1] (N)" in header, header
    first = page.get_attribute("#sweep-table thead th[data-metric]", "data-metric")
    assert page.input_value("#sw-metric") == first, "the chart starts on the measure the table leads with"
    assert page.locator("#plot-sweep .scatterlayer .point").count() == 3, "one marker per point"
    page.wait_for_timeout(500)
    ticks = page.locator("#plot-sweep .xtick text").all_text_contents()
    numbers = [float(t.replace("\u2212", "-")) for t in ticks]  # a tick such as "10 N" raises here
    assert len(numbers) >= 2, ticks
    title = page.locator("#plot-sweep .g-xtitle").text_content()
    assert title == "disturbance.amplitude[1] (N)", f"the unit is in the axis title, the ticks are numbers: {title}"
    page.screenshot(path=shots / "dashboard-sweep.png", full_page=True)
    assert_not_blank(shots / "dashboard-sweep.png")
    assert page.errors == [], page.errors


def test_api_docs_render_from_this_server(app, page, shots):
    """/docs draws every route with Swagger UI, and nothing is fetched from another host."""
    hosts: list[str] = []
    page.on("request", lambda request: hosts.append(urlparse(request.url).netloc))
    page.goto(app.base + "/docs")
    page.locator(".opblock").first.wait_for(timeout=20_000)
    routes = sum(len(methods) for methods in app.get("/openapi.json")["paths"].values())
    assert page.locator(".opblock").count() >= routes, "a block per route (one under each of its tags)"
    assert set(hosts) == {urlparse(app.base).netloc}, f"requests to other hosts: {sorted(set(hosts))}"
    page.screenshot(path=shots / "docs.png")
    assert_not_blank(shots / "docs.png")
    assert page.errors == [], page.errors
