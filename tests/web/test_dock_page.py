"""The job page leads with the docking verdict, as the API's metrics give it (Debian's chromium)."""

from __future__ import annotations

import httpx
import pytest

from tests.support import assert_not_blank

pytestmark = [pytest.mark.timeout(240), pytest.mark.outcome]


# Runs whose verdicts hold with margin on any rounding (started 0 to 1e-6 m apart, AMD EPYC): remus-dock
# crosses with its heading 0.133 rad off the axis (its crab into the current; max_heading_error 0.175)
# and 1.3 mm off it on every path (tests/sim/test_remus_dock.py; 200 of 200 in docs/docking-study.md);
# case2 at 16 s arrives 0.41 to 2.9 rad off. Not case2-ltv at 16 s: 0.12 to 0.31 rad, a draw of the rounding.
@pytest.mark.parametrize(
    "preset, overrides, docked",
    [
        ("remus-dock", {}, True),  # crosses the entry plane crabbing into the current, within the tolerances
        ("case2", {"duration": 16.0}, False),  # frozen-J: crabs into the plane, the nose far off the axis
    ],
    ids=["docked", "not-docked"],
)
def test_the_job_page_leads_with_the_verdict(app, page, shots, preset, overrides, docked):
    body = {"preset": preset, "overrides": overrides, "figures": False}
    job = httpx.post(app.base + "/api/jobs", json=body, timeout=10).json()
    page.goto(app.base + f"/#/jobs/{job['id']}")
    box = page.locator("#dock-verdict")
    box.wait_for(timeout=180_000)
    metrics = app.get(f"/api/jobs/{job['id']}")["metrics"]
    assert metrics["docked"] is docked, metrics["dock_reason"]
    assert box.get_attribute("data-docked") == str(docked).lower()
    text = box.inner_text()
    assert ("Docked" if docked else "Not docked") in text.splitlines()[0], text
    if not docked:
        assert "heading error" in page.locator("#dock-reason").inner_text(), metrics["dock_reason"]
    assert f"{metrics['dock_time_s']:.3g}"[:4] in text, (text, metrics["dock_time_s"])
    above = page.evaluate("() => document.querySelector('#dock-verdict').getBoundingClientRect().top")
    plots = page.evaluate("() => document.querySelector('#plots').getBoundingClientRect().top")
    assert above < plots, "the verdict leads the page, above the plots"
    page.screenshot(path=shots / f"job-verdict-{'docked' if docked else 'missed'}.png")
    assert_not_blank(shots / f"job-verdict-{'docked' if docked else 'missed'}.png")
    assert page.errors == [], page.errors
