"""The dashboard in Debian's chromium: inline validation, a case2 run to the end with its plots,
and a comparison with the paper's numbers."""

from __future__ import annotations

import pytest

from tests.support import assert_not_blank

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
    assert app.get(f"/api/jobs/{job_id}")["status"] == "succeeded"
    assert page.locator("#open-scene").get_attribute("href").endswith(f"?job={job_id}")
    page.wait_for_timeout(500)
    page.screenshot(path=shots / "dashboard-job.png", full_page=True)
    assert_not_blank(shots / "dashboard-job.png")
    page.goto(app.base + "/")
    page.locator(f'#jobs tr[data-job="{job_id}"] .badge.succeeded').wait_for(timeout=10_000)
    page.screenshot(path=shots / "dashboard-jobs.png", full_page=True)
    assert page.errors == [], page.errors


def test_comparison_shows_metrics_beside_the_paper(app, page, shots):
    page.goto(app.base + "/#/compare")
    page.locator("#cmp-duration").wait_for(timeout=20_000)
    page.fill("#cmp-duration", "2")
    page.click("#start-comparison")
    page.wait_for_url("**/#/comparisons/*", timeout=10_000)
    page.locator("#comparison-table").wait_for(timeout=150_000)
    header = page.locator("#comparison-table thead").text_content()
    assert "pmpc-fttsmc" in header and "mpc-smc" in header, header
    assert "0.44" in page.locator("#paper-table").inner_text(), "the paper's settling time is shown"
    assert page.locator("#plot-compare .scatterlayer .trace").count() == 2, "one error curve per controller"
    page.wait_for_timeout(500)
    page.screenshot(path=shots / "dashboard-comparison.png", full_page=True)
    assert_not_blank(shots / "dashboard-comparison.png")
    assert page.errors == [], page.errors
