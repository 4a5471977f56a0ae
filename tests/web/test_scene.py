"""The 3D scene in Debian's chromium: it opens on the vehicle, Whole path shows all of the path; a
run started from the panel is an ordinary job that renders its figures; moving the k_T1 slider
mid-run is applied live (a config_updated event) or restarts the run (a new job); a refused k_T1
snaps back; ``?job=`` replays a job at once with its own config read-only in the panel, and "Run
this again" re-runs it as a new job; ``?comparison=`` replays a comparison with one vehicle per
controller, each with its label, toggle and Follow choice."""

from __future__ import annotations

import re
import time

import httpx
import pytest

from tests.support import assert_not_blank

pytestmark = pytest.mark.timeout(240)
APPLIED, RESTARTED = "Live edit applied", "Run restarted"


def scene_jobs(app, known: set[str]) -> list[dict]:
    return [j for j in app.get("/api/jobs", params={"limit": 500})["data"] if j["id"] not in known]


def test_k_T1_edit_mid_run_is_applied_or_restarts(app, page, shots):
    known = {j["id"] for j in scene_jobs(app, set())}
    page.goto(app.scene + "/")
    run = page.get_by_role("button", name="Run", exact=True)
    run.wait_for(timeout=30_000)
    page.wait_for_timeout(1500)
    page.screenshot(path=shots / "scene-ready.png", timeout=90_000)
    assert_not_blank(shots / "scene-ready.png")

    duration = page.get_by_label("Duration (s)")
    duration.fill("600")
    duration.press("Enter")
    page.get_by_label("Solver").click()  # ipopt runs near real time: the run is still young when k_T1 moves
    page.get_by_role("option", name="ipopt").click()
    page.wait_for_timeout(300)
    run.click()
    page.get_by_text("Running job").wait_for(timeout=30_000)
    deadline = time.monotonic() + 30
    while not (started := [j for j in scene_jobs(app, known) if j["status"] == "running"]):
        assert time.monotonic() < deadline, "the scene's run never showed up as a running job"
        time.sleep(0.2)
    first = started[0]["id"]

    slider = page.locator("[role=slider]").first
    slider.focus()
    slider.press("ArrowRight")  # k_T1 += 10 samples
    page.get_by_text(APPLIED).or_(page.get_by_text(RESTARTED)).first.wait_for(timeout=30_000)
    applied = page.get_by_text(APPLIED).count() > 0
    page.wait_for_timeout(1500)
    page.screenshot(path=shots / "scene-running.png", timeout=90_000)
    assert_not_blank(shots / "scene-running.png")

    page.get_by_role("button", name="Stop", exact=True).click()
    deadline = time.monotonic() + 60
    while any(j["status"] in ("queued", "running") for j in scene_jobs(app, known)):
        assert time.monotonic() < deadline, "Stop did not end the scene's job"
        time.sleep(0.3)
    jobs = scene_jobs(app, known)
    if applied:
        events = app.get(f"/api/jobs/{first}/events")["data"]
        kinds = [e["kind"] for e in events]
        assert "config_updated" in kinds, f"live edit announced but not recorded: {kinds}"
        assert any("allocator.k_T1" in e["detail"] for e in events if e["kind"] == "config_updated"), events
    else:
        assert len(jobs) >= 2, f"a restart needs a new job, got {[(j['id'], j['status']) for j in jobs]}"
        assert app.get(f"/api/jobs/{first}")["status"] == "cancelled"
        restarted = next(j for j in jobs if j["id"] != first)
        assert app.get(f"/api/jobs/{restarted['id']}/config")["allocator"]["k_T1"] == 1410
    assert page.errors == [], page.errors


def test_a_refused_k_T1_snaps_back_mid_run(app, page):
    """Broken 4: k_T1 = 1800 while k_T2 = 1600 is refused; the box and the slider show 1400 again."""
    known = {j["id"] for j in scene_jobs(app, set())}
    page.goto(app.scene + "/")
    run = page.get_by_role("button", name="Run", exact=True)
    run.wait_for(timeout=30_000)
    page.wait_for_timeout(500)
    run.click()  # the scene's runs are paced at real time: 21 s of case2
    page.get_by_text("Running job").wait_for(timeout=30_000)
    thumb = page.locator("[role=slider]").first
    box = thumb.locator(
        "xpath=ancestor::div[contains(@class,'mantine-Slider-root')]/following-sibling::div//input[@inputmode='decimal']"
    )
    assert box.input_value() == "1400" and thumb.get_attribute("aria-valuenow") == "1400"
    box.fill("1800")
    box.press("Enter")
    page.get_by_text("Refused: k_T1 = 1800").wait_for(timeout=10_000)
    page.wait_for_timeout(500)
    assert box.input_value() == "1400", f"the box shows {box.input_value()} after the refusal"
    assert thumb.get_attribute("aria-valuenow") == "1400", thumb.get_attribute("aria-valuenow")
    jobs = scene_jobs(app, known)
    assert len(jobs) == 1, f"a refused edit neither restarts nor adds a job: {[(j['id'], j['status']) for j in jobs]}"
    assert jobs[0]["figures"] is True, "a run started from the scene renders its figures, as any job"
    events = app.get(f"/api/jobs/{jobs[0]['id']}/events")["data"]
    assert not [e for e in events if e["kind"] == "config_updated"], events
    page.get_by_role("button", name="Stop", exact=True).click()
    wait_for(lambda: all(j["status"] not in ("queued", "running") for j in scene_jobs(app, known)), 60, "Stop")
    assert page.errors == [], page.errors


def replay_time(page) -> float:
    """The replay slider's value (its thumb is the first slider on the page when Replay comes first)."""
    return float(page.locator("[role=slider]").first.get_attribute("aria-valuenow"))


def test_the_scene_opens_on_the_vehicle_and_whole_path_shows_all_of_it(app, page, shots):
    page.goto(app.scene + "/")
    page.get_by_role("button", name="Whole path").wait_for(timeout=30_000)
    page.wait_for_timeout(2500)
    page.screenshot(path=shots / "scene-default-view.png", timeout=90_000)
    assert_not_blank(shots / "scene-default-view.png")
    page.get_by_role("button", name="Whole path").click(timeout=120_000)
    page.wait_for_timeout(2500)
    page.screenshot(path=shots / "scene-whole-path.png", timeout=90_000)
    assert_not_blank(shots / "scene-whole-path.png")
    page.get_by_role("button", name="Frame vehicle").click(timeout=120_000)
    assert page.errors == [], page.errors


def test_replay_of_a_finished_job_shows_its_own_config_and_runs_it_again(app, page, shots):
    job = httpx_post(app, {"preset": "case2-ltv", "overrides": {"duration": 12.0}, "figures": False})
    wait_for(lambda: app.get(f"/api/jobs/{job}")["status"] == "succeeded", 90, "the job to replay")
    known = {j["id"] for j in scene_jobs(app, set())}
    page.goto(f"{app.scene}/?job={job}")
    page.get_by_text(f"Replay of job {job[:8]}").first.wait_for(timeout=30_000)
    replay = page.get_by_text("Replay", exact=True).first.bounding_box()
    run = page.get_by_text("Run", exact=True).first.bounding_box()
    assert replay["y"] < run["y"], f"the Replay folder (y={replay['y']}) comes before Run (y={run['y']})"
    wait_for(lambda: replay_time(page) > 0.5, 30, "the replay to play without pressing Play (its time is 0 at load)")
    page.get_by_text(f"Job {job[:8]}: its own config").wait_for(timeout=10_000)
    assert page.get_by_label("Preset").input_value() == "case2-ltv", "the replayed job's scenario, not the default"
    assert page.get_by_label("Preset").is_disabled() and page.get_by_label("Duration (s)").is_disabled(), "read-only"
    assert page.get_by_label("Duration (s)").input_value() == "12"
    page.get_by_text("PMPC", exact=True).click()
    prediction = page.get_by_label("prediction", exact=True)
    prediction.wait_for(timeout=10_000)
    assert prediction.input_value() == "ltv", f"case2-ltv's own prediction, shown {prediction.input_value()!r}"
    page.get_by_text("No edits").wait_for(timeout=10_000)
    page.screenshot(path=shots / "scene-replay-config.png", timeout=90_000)
    assert_not_blank(shots / "scene-replay-config.png")
    page.get_by_label("Follow", exact=True).click()
    page.get_by_role("option", name="vehicle").click()
    page.wait_for_timeout(1500)
    page.screenshot(path=shots / "scene-follow.png", timeout=90_000)
    assert_not_blank(shots / "scene-follow.png")

    page.get_by_role("button", name="Run this again").click(timeout=120_000)
    wait_for(lambda: scene_jobs(app, known), 30, "the rerun to show up as a job")
    (rerun,) = scene_jobs(app, known)
    assert rerun["rerun_of"] == job and rerun["id"] != job, rerun
    page.get_by_text(f"A rerun of {job[:8]}").first.wait_for(timeout=30_000)
    original = app.get(f"/api/jobs/{job}")
    assert original["status"] == "succeeded" and rerun["id"] in original["reruns"], original
    wait_for(lambda: app.get(f"/api/jobs/{rerun['id']}")["status"] not in ("queued", "running"), 120, "the rerun")
    assert page.errors == [], page.errors


def test_comparison_replay_has_one_vehicle_per_controller(app, page, shots):
    controllers = ["pmpc-fttsmc", "mpc-smc"]
    body = {"preset": "case2", "controllers": controllers, "overrides": {"duration": 10.0}, "figures": False}
    response = httpx.post(app.base + "/api/comparisons", json=body, timeout=10)
    assert response.status_code == 202, response.text
    comparison = response.json()["id"]
    wait_for(lambda: app.get(f"/api/comparisons/{comparison}")["status"] == "done", 120, "the comparison")
    page.goto(f"{app.scene}/?comparison={comparison}")
    status = page.get_by_text(f"Replay of comparison {comparison[:8]}").first
    status.wait_for(timeout=30_000)
    assert f"2 vehicles ({', '.join(controllers)})" in status.inner_text(), status.inner_text()
    for name in controllers:
        legend = page.locator("b").filter(has_text=re.compile(f"^{re.escape(name)}$"))
        assert legend.count() == 1, f"{name}: {legend.count()} legend entries"
        labels = page.locator(".u-label").filter(has_text=name).all_inner_texts()  # at once: charts redraw
        assert labels.count(name) == 3, f"{name} needs a line in the error, roll and pitch charts: {labels}"
    wait_for(lambda: replay_time(page) > 0.5, 30, "the comparison to play without pressing Play")
    page.screenshot(path=shots / "scene-comparison.png", timeout=90_000)
    assert_not_blank(shots / "scene-comparison.png")
    for name in controllers:  # one show/hide toggle per vehicle, and a Follow choice
        assert page.get_by_role("checkbox", name=name).is_checked(), f"{name}'s toggle"
    page.get_by_role("checkbox", name=controllers[1]).uncheck()
    assert not page.get_by_role("checkbox", name=controllers[1]).is_checked()
    page.get_by_label("Follow", exact=True).click()
    options = page.get_by_role("option")
    assert [options.nth(i).inner_text() for i in range(options.count())] == ["nobody", *controllers]
    options.filter(has_text=controllers[0]).click()
    page.wait_for_timeout(1500)
    page.screenshot(path=shots / "scene-comparison-follow.png", timeout=90_000)
    assert_not_blank(shots / "scene-comparison-follow.png")
    assert page.errors == [], page.errors


def wait_for(ready, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.3)


def httpx_post(app, body: dict) -> str:
    response = httpx.post(app.base + "/api/jobs", json=body, timeout=10)
    assert response.status_code == 202, response.text
    return response.json()["id"]
