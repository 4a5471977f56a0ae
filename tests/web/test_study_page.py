"""A docking study on the Sweep page, in Debian's chromium: the success rate with its Wilson
interval leads, the p5/p50/p95 envelope of the position error and the entry-plane crossings
(coloured by verdict, against the funnel's circle) are drawn from the API's study."""

from __future__ import annotations

import httpx
import pytest

from tests.support import assert_not_blank

pytestmark = pytest.mark.timeout(400)
STUDY = {
    "preset": "case2",
    "mode": "monte_carlo",
    "parameters": [
        {"field": "navigation.seed", "low": 0, "high": 1000},
        {"field": "dock.max_heading_error", "low": 0.3, "high": 1.6},
    ],
    "samples": 6,
    "seed": 3,
    "overrides": {"navigation.kind": "acoustic"},
}


def test_study_page_leads_with_the_success_rate(app, page, shots):
    answer = httpx.post(app.base + "/api/sweeps", json=STUDY, timeout=30)
    assert answer.status_code == 202, answer.text
    sweep_id = answer.json()["id"]
    page.goto(f"{app.base}/#/sweeps/{sweep_id}")
    page.wait_for_function("() => document.querySelector('.sub').textContent.endsWith('· done')", timeout=300_000)
    page.locator("#study").wait_for(state="visible", timeout=10_000)
    study = app.get(f"/api/sweeps/{sweep_id}/study")
    summary = study["summary"]
    headline = page.locator("#study-rate").inner_text()
    assert f"({summary['docked']} of {summary['runs']} runs" in headline, headline
    assert f"{100 * summary['wilson_low']:.1f} % to {100 * summary['wilson_high']:.1f} %" in headline, headline
    assert page.locator("#study-progress .progress").count() == 0, "no progress bar once the study is done"
    page.wait_for_timeout(800)  # the charts draw on the next animation frame
    assert page.locator("#plot-envelope .scatterlayer .trace").count() == 3, "p95, p5 (filled to p95) and the median"
    assert page.locator("#plot-envelope .ytick text").count() >= 2
    crossed = {True: 0, False: 0}
    for c in study["crossings"]:
        crossed[c["docked"]] += 1
    markers = page.locator("#plot-crossings .scatterlayer .trace")
    assert markers.count() == 2
    assert markers.nth(0).locator(".point").count() == crossed[True], "green: the runs that docked"
    assert markers.nth(1).locator(".point").count() == crossed[False], "red: the runs that did not"
    assert page.locator("#plot-crossings .shapelayer path").count() == 1, "the funnel's circle"
    legend = page.locator("#plot-crossings .legendtext").all_text_contents()
    assert legend == [f"docked ({crossed[True]})", f"not docked ({crossed[False]})"], legend
    page.screenshot(path=shots / "dashboard-study.png", full_page=True)
    assert_not_blank(shots / "dashboard-study.png")
    assert page.errors == [], page.errors
