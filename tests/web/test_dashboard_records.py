"""The dashboard's records in Debian's chromium: angles typed in degrees, a sweep whose defaults
submit and whose table leads with what varies, Rerun (a new job, linked both ways) and Delete (after
a confirmation), the compile status of a job's first run, the live-edit panel's replies, and the
past comparisons and sweeps listed and opened by their short ids."""

from __future__ import annotations

import json
import math

import httpx
import pytest

from tests.support import assert_not_blank, wait_until

pytestmark = pytest.mark.timeout(240)


def post(app, path: str, body: dict | None = None) -> dict:
    answer = httpx.post(app.base + path, json=body, timeout=10)
    assert answer.status_code in (200, 202), answer.text
    return answer.json()


def ended(app, job_id: str, timeout: float = 120.0) -> dict:
    return wait_until(
        lambda: (j := app.get(f"/api/jobs/{job_id}"))["status"] not in ("queued", "running") and j, timeout, "end"
    )


def test_the_form_shows_and_takes_angles_in_degrees(app, page, shots):
    page.goto(app.base + "/")
    roll = page.locator("#f-constraints-docking-roll_max")
    roll.wait_for(state="attached", timeout=20_000)
    page.click("details:has(#f-constraints-docking-roll_max) > summary")
    assert roll.input_value() == "3", f"case2's docking roll bound pi/60 reads as 3 degrees, not {roll.input_value()}"
    label = page.locator('.field[data-field="constraints.docking.roll_max"]').inner_text()
    assert "(deg)" in label and "90" in label, f"unit and bounds in degrees: {label}"
    page.fill("#f-constraints-docking-roll_max", "2")
    page.fill("#f-duration", "0.3")
    page.uncheck("#figures")
    page.screenshot(path=shots / "dashboard-form-degrees.png", full_page=True)
    page.click("#submit-run")
    page.wait_for_url("**/#/jobs/*", timeout=10_000)
    job_id = page.url.rsplit("/", 1)[-1]
    config = app.get(f"/api/jobs/{job_id}/config")
    assert math.isclose(config["constraints"]["docking"]["roll_max"], math.radians(2), rel_tol=1e-12), config[
        "constraints"
    ]
    assert page.errors == [], page.errors


def test_the_sweep_defaults_submit_and_the_table_leads_with_what_varies(app, page, shots):
    page.goto(app.base + "/#/sweep")
    page.locator(".sw-field").first.wait_for(timeout=20_000)
    page.select_option("#sw-mode", "monte_carlo")
    assert page.input_value(".sw-field") == "allocator.k_T1"
    low, high = float(page.input_value(".sw-low")), float(page.input_value(".sw-high"))
    assert low <= high <= 1600, f"k_T1's default range {low}-{high} stays at or below case2's k_T2 = 1600"
    page.fill("#sw-samples", "3")
    page.fill("#sw-duration", "0.3")  # only the duration changed: the range is the default one
    page.click("#start-sweep")
    page.wait_for_url("**/#/sweeps/*", timeout=10_000)
    sweep_id = page.url.rsplit("/", 1)[-1]
    page.wait_for_function("() => document.querySelector('.sub').textContent.endsWith('· done')", timeout=150_000)
    sweep = app.get(f"/api/sweeps/{sweep_id}")

    def spread(m: str) -> float:
        s = sweep["table"]["summary"][m]
        if s["count"] < 2 or s["min"] is None:
            return -1.0
        return (s["max"] - s["min"]) / max(abs(s["max"]), abs(s["min"]), 1e-12)

    shown = page.eval_on_selector_all(
        "#sweep-table thead th[data-metric]", "(ths) => ths.map((th) => th.dataset.metric)"
    )
    timing = ("wall_time", "build_time", "real_time_factor", "solve_time_ms.")  # vary with the load
    expected = sorted(sweep["table"]["metrics"], key=lambda m: (m.startswith(timing), -spread(m)))
    assert shown == expected[: len(shown)], f"led by spread, computing times last: {[(m, spread(m)) for m in shown]}"
    assert not shown[0].startswith(timing), shown
    k = [
        float(t)
        for t in page.eval_on_selector_all(
            "#sweep-table tbody tr:not(.summary) td:first-child", "(tds) => tds.map((td) => td.textContent)"
        )
    ]
    assert k == sorted(k) and len(k) == 3, f"rows sorted by the swept field: {k}"
    assert page.locator("#sweep-table tr.summary").count() == 3, "min-max, mean and std, and count per measure"
    page.screenshot(path=shots / "dashboard-sweep-defaults.png", full_page=True)
    assert_not_blank(shots / "dashboard-sweep-defaults.png")
    assert page.errors == [], page.errors


def test_a_refused_sweep_point_names_the_range_to_change(app, page):
    page.goto(app.base + "/#/sweep")
    page.locator(".sw-field").first.wait_for(timeout=20_000)
    page.select_option("#sw-mode", "monte_carlo")
    page.fill(".sw-low", "1500")
    page.fill(".sw-high", "1700")  # past case2's k_T2 = 1600
    page.fill("#sw-samples", "6")
    page.click("#start-sweep")
    error = page.locator(".form-error")
    page.wait_for_function("() => document.querySelector('.form-error').textContent !== ''", timeout=10_000)
    text = error.inner_text()
    assert "k_T2 (1600) must not be before k_T1" in text, text
    assert "change the range allocator.k_T1 from 1500 to 1700" in text, text


def test_rerun_makes_a_new_job_linked_both_ways_and_delete_asks_first(app, page, shots):
    original = post(app, "/api/jobs", {"preset": "case1", "overrides": {"duration": 0.3}, "figures": False})
    ended(app, original["id"])
    page.goto(app.base + f"/#/jobs/{original['id']}")
    page.locator("#rerun-job").wait_for(timeout=20_000)
    assert page.locator("#cancel-job").is_hidden(), "an ended job has no Cancel"
    page.click("#rerun-job")
    page.wait_for_function(
        f"() => location.hash.startsWith('#/jobs/') && !location.hash.endsWith('{original['id']}')", timeout=10_000
    )
    rerun_id = page.url.rsplit("/", 1)[-1]
    page.locator("#rerun-of a").wait_for(timeout=10_000)
    assert page.get_attribute("#rerun-of a", "href") == f"#/jobs/{original['id']}"
    ended(app, rerun_id)
    page.goto(app.base + f"/#/jobs/{original['id']}")
    page.locator("#reruns a").wait_for(timeout=10_000)
    assert page.get_attribute("#reruns a", "href") == f"#/jobs/{rerun_id}", "the original links to its re-run"
    assert app.get(f"/api/jobs/{original['id']}")["status"] == "succeeded", "the original stays as it was"
    page.screenshot(path=shots / "dashboard-job-rerun.png", full_page=True)

    page.click("#delete-job")
    page.locator("#confirm-delete").wait_for(timeout=5_000)
    assert app.get(f"/api/jobs/{original['id']}")["id"] == original["id"], "nothing deleted before the confirmation"
    page.screenshot(path=shots / "dashboard-job-delete.png")
    page.click("#confirm-delete-yes")
    page.wait_for_function("() => location.hash === '#/'", timeout=10_000)
    assert httpx.get(app.base + f"/api/jobs/{original['id']}", timeout=10).status_code == 404
    assert page.errors == [], page.errors


def test_the_job_page_says_when_native_code_is_compiling(app, page, shots):
    """The worker's compile report (JobPublic.compiling) as the page shows it, the state stubbed: a
    cold compile cannot be had on demand on a machine whose cache is warm."""
    job = post(app, "/api/jobs", {"preset": "case2", "pace": 1.0, "figures": False})
    try:
        state = {
            **app.get(f"/api/jobs/{job['id']}"),
            "status": "running",
            "progress": 0.0,
            "compiling": {"built": 3, "total": 7},
        }
        page.route(
            f"**/api/jobs/{job['id']}",
            lambda route: route.fulfill(status=200, content_type="application/json", body=json.dumps(state)),
        )
        page.route_web_socket("**/ws/jobs/**", lambda ws: None)  # a socket that stays silent: no frame yet
        page.goto(app.base + f"/#/jobs/{job['id']}")
        status = page.locator("#compiling")
        status.wait_for(timeout=20_000)
        text = status.inner_text()
        assert "compiling native code for this configuration (first run only)" in text and "3 of 7" in text, text
        page.screenshot(path=shots / "dashboard-job-compiling.png")
        assert_not_blank(shots / "dashboard-job-compiling.png")
    finally:
        httpx.post(app.base + f"/api/jobs/{job['id']}/cancel", timeout=10)


def test_the_live_edit_panel_shows_replies_and_refusals(app, page, shots):
    job = post(app, "/api/jobs", {"preset": "case2", "pace": 0.5, "figures": False})  # 42 s: time to edit it
    try:
        page.goto(app.base + f"/#/jobs/{job['id']}")
        page.locator("#live-edit").wait_for(timeout=20_000)
        wait_until(lambda: app.get(f"/api/jobs/{job['id']}")["progress"] > 0, 60, "the job runs")
        page.click("#live-edit details:has(#live-fttsmc-k1) > summary")
        page.fill("#live-fttsmc-k1", "0.5")
        page.press("#live-fttsmc-k1", "Enter")
        page.locator("#live-replies li.ok").wait_for(timeout=10_000)
        assert "fttsmc.k1: sent" in page.inner_text("#live-replies li.ok")
        page.click("#live-edit details:has(#live-pmpc-Np) > summary")
        page.fill("#live-pmpc-Np", "20")
        page.press("#live-pmpc-Np", "Enter")
        page.locator("#live-replies li.refused").wait_for(timeout=10_000)
        assert "cannot change mid-run" in page.inner_text("#live-replies li.refused")
        assert page.input_value("#live-pmpc-Np") != "20", "a refused value goes back to the one in force"
        page.fill("#live-allocator-k_T1", "1700")  # after k_T2 = 1600: invalid
        page.press("#live-allocator-k_T1", "Enter")
        page.wait_for_function(
            "() => document.querySelectorAll('#live-replies li.refused').length >= 2", timeout=10_000
        )
        assert "must not be before" in page.inner_text("#live-replies li.refused >> nth=0")
        page.screenshot(path=shots / "dashboard-job-live-edit.png", full_page=True)
    finally:
        httpx.post(app.base + f"/api/jobs/{job['id']}/cancel", timeout=10)
    assert page.errors == [], page.errors


def test_past_comparisons_and_sweeps_are_listed_and_open_by_short_id(app, page, shots):
    comparison = post(
        app, "/api/comparisons", {"preset": "case1", "controllers": ["pmpc-fttsmc"], "overrides": {"duration": 0.2}}
    )
    sweep = post(
        app,
        "/api/sweeps",
        {
            "preset": "case1",
            "mode": "grid",
            "parameters": [{"field": "fttsmc.k1", "values": [1, 2]}],
            "overrides": {"duration": 0.2},
        },
    )
    for kind, group in (("compare", comparison), ("sweep", sweep)):
        page.goto(app.base + f"/#/{kind}")
        row = page.locator(f'tr[data-group="{group["id"]}"]')
        row.wait_for(timeout=20_000)
        assert page.locator("[id^=past-] tbody tr").first.get_attribute("data-group") == group["id"], "newest first"
        assert "case1" in row.inner_text()
        page.screenshot(path=shots / f"dashboard-{kind}-past.png", full_page=True)
        row.locator("a").click()
        page.wait_for_url(f"**/#/{'comparisons' if kind == 'compare' else 'sweeps'}/{group['id'][:8]}", timeout=10_000)
        page.locator(".mono").first.wait_for(timeout=10_000)
        assert page.locator("#not-found").count() == 0, f"the short id opens the {kind}"
    job_id = comparison["jobs"][0]["id"]
    page.goto(app.base + f"/#/jobs/{job_id[:8]}")
    page.locator("#in-group a").wait_for(timeout=20_000)
    assert page.get_attribute("#in-group a", "href") == f"#/comparisons/{comparison['id']}", (
        "a job links to its comparison"
    )
    assert page.errors == [], page.errors


def test_a_sweep_over_an_angle_is_typed_and_shown_in_degrees(app, page):
    page.goto(app.base + "/#/sweep")
    page.locator(".sw-field").first.wait_for(timeout=20_000)
    page.select_option(".sw-field", "constraints.docking.roll_max")
    assert "now 3 deg" in page.inner_text(".sw-parameter .hint"), "case2's docking roll bound pi/60 in degrees"
    page.fill(".sw-values", "2, 4")
    page.fill("#sw-duration", "0.2")
    page.click("#start-sweep")
    page.wait_for_url("**/#/sweeps/*", timeout=10_000)
    sweep = app.get(f"/api/sweeps/{page.url.rsplit('/', 1)[-1]}")
    stored = sorted(r["values"]["constraints.docking.roll_max"] for r in sweep["table"]["rows"])
    assert stored == pytest.approx([math.radians(2), math.radians(4)], rel=1e-12), stored
    page.locator("#sweep-table tbody tr").first.wait_for(timeout=20_000)
    shown = page.eval_on_selector_all(
        "#sweep-table tbody tr:not(.summary) td:first-child", "(tds) => tds.map((td) => td.textContent)"
    )
    assert shown == ["2", "4"], f"the table reads in degrees: {shown}"
    assert "(deg)" in page.inner_text("#sweep-table thead")


def test_the_solve_time_axis_is_robust_to_single_spikes(app, page):
    """Typical solves of 0.1 ms stay visible beside two spikes of 40 and 80 ms: the axis runs to
    1.5 x p99 and the spikes are counted (web/js/pages/job.js robustRange); without spikes, autorange."""
    page.goto(app.base + "/")
    page.locator("#jobs").wait_for(timeout=20_000)
    spiky, calm = page.evaluate(
        """async () => { const { robustRange } = await import('/js/pages/job.js');
        const typical = Array.from({ length: 400 }, (_, i) => 0.1 + 0.01 * (i % 5));
        return [robustRange([...typical, 40, 80]), robustRange(typical)]; }"""
    )
    assert spiky["spikes"] == 2 and spiky["max"] == 80, spiky
    assert 0.14 < spiky["top"] < 0.22, f"the axis ends near the typical solves, not at the spikes: {spiky}"
    assert calm is None, calm
