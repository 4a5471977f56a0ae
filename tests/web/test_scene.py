"""The 3D scene in Debian's chromium: a run started from the panel is an ordinary job; moving the
k_T1 slider mid-run is applied live (a config_updated event) or restarts the run (a new job)."""

from __future__ import annotations

import time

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
    page.screenshot(path=shots / "scene-ready.png")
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
    page.screenshot(path=shots / "scene-running.png")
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
        restarted = [j for j in jobs if j["id"] != first][0]
        assert app.get(f"/api/jobs/{restarted['id']}/config")["allocator"]["k_T1"] == 1410
    assert page.errors == [], page.errors


def test_replay_of_a_finished_job_by_url(app, page, shots):
    job = httpx_post(app, {"preset": "case2", "overrides": {"duration": 3.0}, "figures": False})
    deadline = time.monotonic() + 90
    while app.get(f"/api/jobs/{job}")["status"] != "succeeded":
        assert time.monotonic() < deadline, "the job to replay did not finish"
        time.sleep(0.3)
    page.goto(f"{app.scene}/?job={job}")
    page.get_by_text(f"Replay of job {job[:8]}").wait_for(timeout=30_000)
    page.get_by_text("Replay", exact=True).click()  # open the folder
    page.get_by_role("button", name="Play / pause").click()
    page.wait_for_timeout(2000)
    page.screenshot(path=shots / "scene-replay.png")
    assert_not_blank(shots / "scene-replay.png")


def httpx_post(app, body: dict) -> str:
    import httpx

    response = httpx.post(app.base + "/api/jobs", json=body, timeout=10)
    assert response.status_code == 202, response.text
    return response.json()["id"]
