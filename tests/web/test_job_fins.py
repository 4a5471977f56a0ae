"""The job page of a run on a propeller and fins (vehicle.actuation; Debian's chromium): a chart of
the fin angles as stored, against their angle limit; a run on generalized forces has none."""

from __future__ import annotations

import math

import httpx
import pytest

from tests.support import assert_not_blank
from tests.web.jobs import opened

pytestmark = pytest.mark.timeout(300)

FINS = ("rudder_upper", "rudder_lower", "stern_port", "stern_starboard")


def test_the_fins_move_against_their_limits(app, page, shots):
    metrics, columns = opened(app, page, {"duration": 3.0, "vehicle.actuation": "remus-fins"})
    drawn = page.evaluate("() => document.getElementById('plot-fins').data.map((d) => ({ name: d.name, y: d.y }))")
    by_name = {d["name"]: d["y"] for d in drawn}
    for fin in FINS:
        angles = [v * 180 / math.pi for v in columns[f"act_{fin}"]]
        assert by_name[fin.replace("_", " ")] == pytest.approx(angles), f"{fin}'s angle as stored, in degrees"
    limit = metrics["actuator_limits"]["rudder_upper"] * 180 / math.pi
    assert limit == pytest.approx(13.6)
    bounds = [d for d in drawn if (d["name"] or "").startswith("angle limit")]
    assert bounds and bounds[0]["y"][0] == pytest.approx(limit), "the limit drawn"
    assert max(abs(v) for fin in FINS for v in columns[f"act_{fin}"]) > 0, "the fins moved"
    page.screenshot(path=shots / "job-fins.png", full_page=True)
    assert_not_blank(shots / "job-fins.png")
    assert page.errors == [], page.errors


def test_a_run_on_generalized_forces_has_no_fin_chart(app, page):
    body = {"preset": "case2", "overrides": {"duration": 1.0}, "figures": False}
    job = httpx.post(app.base + "/api/jobs", json=body, timeout=10).json()
    page.goto(app.base + f"/#/jobs/{job['id']}")
    page.locator("#smoothness").wait_for(timeout=240_000)
    assert page.locator("#plot-fins").count() == 0
    assert page.errors == [], page.errors
