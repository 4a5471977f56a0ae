"""The job page shows the mission's measures (Debian's chromium): the smoothness table as the metrics
give it, the force against vehicle.tau_max with the saturated samples shaded, truth against the
acoustic navigation's estimate with the USBL fixes marked, the observer against the lumped
disturbance of a current, and the events in the server's words; a run on perfect navigation without limits shows none of the extras."""

from __future__ import annotations

import math

import pytest

from tests.support import assert_not_blank
from tests.web.jobs import opened

pytestmark = pytest.mark.timeout(300)

MISSION = {
    "duration": 16.0,
    "navigation.kind": "acoustic",
    "current.speed": 0.2,
    "current.heading": "90deg",
    "vehicle.tau_max": [600, 450, 450, 20, 300, 300],
    "allocator.trigger": "range",
    "allocator.signal_range": 12.0,
}


def traces(page, plot: str) -> list[dict]:
    """The plotly traces drawn in ``#plot`` (name, x, y)."""
    return page.evaluate(
        f"() => document.getElementById('{plot}').data.map((d) => ({{ name: d.name, x: d.x, y: d.y }}))"
    )


def shaded(page, plot: str, color: str) -> int:
    return page.evaluate(
        f"() => (document.getElementById('{plot}').layout.shapes || []).filter((s) => s.fillcolor === '{color}').length"
    )


SHOWN = 5e-3  # the page shows three significant digits


def test_a_mission_run_shows_smoothness_saturation_navigation_and_the_lumped_disturbance(app, page, shots):
    metrics, columns = opened(app, page, MISSION)
    smooth = metrics["smoothness"]
    rows = page.locator("#smoothness tbody tr")
    assert rows.count() == 6
    surge = rows.nth(0).locator("td").all_inner_texts()
    assert surge[0].startswith("surge") and float(surge[1]) == pytest.approx(smooth["variation_N"][0], rel=SHOWN)
    assert float(surge[2]) == pytest.approx(smooth["variation_by_phase_N"]["search"][0], rel=SHOWN), surge
    assert float(surge[6]) == pytest.approx(math.sqrt(smooth["high_band_power"][0]), rel=SHOWN), surge
    assert float(page.inner_text("#smooth-chattering")) == pytest.approx(metrics["chattering_N"], rel=SHOWN)

    saturated = metrics["saturation_fraction"][0]
    assert saturated > 0.01, f"surge saturated only {saturated:.3f} of the run: the shading would prove nothing"
    assert shaded(page, "plot-tau", "rgba(209,73,91,0.16)") > 0, "the saturated samples are shaded"
    note = page.locator("#plot-tau").locator("xpath=preceding-sibling::p[1]").inner_text()
    assert f"{100 * saturated:.3g}"[:3] in note, (note, saturated)  # every sample drawn: the metric's share

    fixes = sorted({v for v in columns["usbl_fix_t"] if v is not None})
    assert len(fixes) >= 10, f"{len(fixes)} USBL fixes in 16 s at 1 Hz"
    marked = [t for t in traces(page, "plot-nav-error") if (t["name"] or "").startswith("USBL fix")]
    assert len(marked) == 1 and marked[0]["x"] == pytest.approx(fixes), "each fix marked at its time"
    position = {t["name"]: t["y"] for t in traces(page, "plot-nav-position")}
    assert position["x (truth)"] == pytest.approx(columns["x"]) and position["x̂ (estimate)"] == pytest.approx(
        columns["eta_hat_1"]
    )

    k = len(columns["t"]) // 2
    lumped = columns["tau_d_2"][k] + columns["tau_c_2"][k]
    page.select_option("#force-axis", "1")  # sway: the cross current's effect is largest there
    page.wait_for_timeout(800)
    truth = {t["name"]: t["y"] for t in traces(page, "plot-disturbance")}
    drawn = truth["lumped truth τ_d + current's effect"][k]
    assert drawn == pytest.approx(lumped) and abs(columns["tau_c_2"][k]) > 1.0, (drawn, lumped)
    page.locator("#events tbody").wait_for()
    words = app.get("/api/health")["events"]["signal_range_entered"]
    assert words in page.inner_text("#events"), "the event in the server's words (the page keeps none)"
    page.screenshot(path=shots / "job-mission.png", full_page=True)
    assert_not_blank(shots / "job-mission.png")
    assert page.errors == [], page.errors


def test_a_plain_run_has_no_navigation_charts_and_nothing_saturated(app, page, shots):
    metrics, _ = opened(app, page, {"duration": 3.0})
    assert page.locator("#plot-nav-error").count() == 0 and page.locator("#plot-nav-position").count() == 0
    assert shaded(page, "plot-tau", "rgba(209,73,91,0.16)") == 0
    assert "No actuator limit" in page.locator("#plot-tau").locator("xpath=preceding-sibling::p[1]").inner_text()
    assert page.locator("#smoothness tbody tr").count() == 6 and metrics["smoothness"]["high_band_rms_N"] > 0
    names = [t["name"] for t in traces(page, "plot-disturbance")]
    assert names == ["τ_d (truth)", "estimate τ̂_d"], names
    page.screenshot(path=shots / "job-plain.png", full_page=True)
    assert page.errors == [], page.errors
