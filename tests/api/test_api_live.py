"""Live edits of a running job (POST /api/jobs/{id}/updates), the dashboard's static files and plotly.js."""

from __future__ import annotations

import json

import pytest

from tests.support import LONG, SHORT, make_client, submit, wait_ended, wait_progress, wait_until

pytestmark = pytest.mark.timeout(150)


@pytest.mark.parametrize("fused", ["off", "on"], ids=["step-by-step", "fused"])
def test_live_edit_applies_and_is_recorded(tmp_path, fused, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        overrides = {"duration": 30.0, "allocator.k_T1": 2400, "allocator.k_T2": 2800, "solver.fused": fused}
        job = submit(client, {**LONG, "overrides": overrides})
        wait_progress(client, job["id"])
        answer = client.post(
            f"/api/jobs/{job['id']}/updates", json={"overrides": {"fttsmc.k1": 0.5, "allocator.k_T1": 2500}}
        )
        assert answer.status_code == 200, answer.text
        body = answer.json()
        assert body["sent"] and not body["restart_needed"], body
        assert sorted(body["live"]) == ["allocator.k_T1", "fttsmc.k1"], body

        restart = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": {"pmpc.Np": 20}}).json()
        assert restart["restart_needed"] and not restart["sent"] and restart["restart"] == ["pmpc.Np"], restart

        for overrides, field in (({"fttsmc.k1": -1}, "fttsmc.k1"), ({"nope.x": 1}, "nope.x")):
            bad = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": overrides})
            assert bad.status_code == 422, bad.text
            assert any(e["loc"][-1].startswith(field) for e in bad.json()["detail"]), bad.json()

        client.post(f"/api/jobs/{job['id']}/cancel")
        wait_ended(client, job["id"], timeout=60)
        events = client.get(f"/api/jobs/{job['id']}/events").json()["data"]
        updated = [e for e in events if e["kind"] == "config_updated"]
        assert len(updated) == 1, f"expected one config_updated event, got {events}"
        assert json.loads(updated[0]["detail"]) == {"fttsmc.k1": 0.5, "allocator.k_T1": 2500}
        assert updated[0]["k"] > 0

        ended = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": {"fttsmc.k1": 0.4}})
        assert ended.status_code == 409, ended.text


@pytest.mark.parametrize("pace", [6.0, 24.0])
def test_live_edit_replies_agree_with_the_events(tmp_path, pace, database_url):
    """The reply's k_next bounds the sample of the config_updated event, at a pace whose lead is the
    50-sample floor (6x) and at one that runs more than that while the edit travels (24x: 120
    samples in 0.5 s); an edit that comes with a cancel never runs and is not recorded as applied; a
    job answered as running has started."""
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        job = submit(client, {**LONG, "overrides": {"duration": 5.0 * pace}, "pace": pace})
        assert job["status"] == "running" and job["started_at"] is not None, job
        queued = submit(client, SHORT)
        assert queued["status"] == "queued" and queued["started_at"] is None, queued
        wait_progress(client, job["id"])
        reply = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": {"fttsmc.k1": 0.5}}).json()
        assert reply["sent"], reply
        past = client.get(f"/api/jobs/{job['id']}").json()["progress"] + 0.05  # 1.5 s on: the edit has run
        wait_until(lambda: client.get(f"/api/jobs/{job['id']}").json()["progress"] >= past, 30, "the job to run on")
        last = client.post(f"/api/jobs/{job['id']}/updates", json={"overrides": {"fttsmc.k1": 0.4}}).json()
        client.post(f"/api/jobs/{job['id']}/cancel")
        ended = wait_ended(client, job["id"], timeout=60)
        assert ended["status"] == "cancelled", ended
        samples = ended["metrics"]["samples"]
        updated = [e for e in events(client, job["id"]) if e["kind"] == "config_updated"]
        first = updated[0]
        assert json.loads(first["detail"]) == {"fttsmc.k1": 0.5}
        assert first["k"] <= reply["k_next"], f"applied at {first['k']}, after the reply's k_next {reply['k_next']}"
        for e in updated[1:]:
            assert e["k"] <= last["k_next"] and e["k"] < samples, f"{e} recorded, but the run stopped at {samples}"
        wait_ended(client, queued["id"])


def events(client, job_id: str) -> list[dict]:
    return client.get(f"/api/jobs/{job_id}/events").json()["data"]


def test_dashboard_and_plotly_are_served(tmp_path):
    with make_client(tmp_path, workers=1) as client:
        page = client.get("/")
        assert page.status_code == 200 and "<html" in page.text.lower(), page.text[:200]
        plotly = client.get("/vendor/plotly.min.js")
        assert plotly.status_code == 200 and len(plotly.content) > 1_000_000, len(plotly.content)
        assert client.get("/api/scene").json() == {"enabled": False, "port": 8080}
        assert client.get("/api/health").status_code == 200, "API routes keep precedence over the static mount"
        wait_ended(client, submit(client, SHORT)["id"])


def test_the_trigger_and_the_signal_range_are_refused_once_the_transition_started(tmp_path, database_url):
    """Under the range trigger the signal range is a live edit until the trigger fires; once the
    transition has started (here: the vehicle is inside a 1 km range from its first sample) an edit of
    allocator.signal_range or allocator.trigger is refused up front, 422 naming the field and why,
    nothing reaching the job, while other live edits still apply."""
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        by_range = {"duration": 30.0, "allocator.trigger": "range"}
        waiting = submit(client, {**LONG, "overrides": {**by_range, "allocator.signal_range": 0.5}})
        wait_progress(client, waiting["id"])
        early = client.post(f"/api/jobs/{waiting['id']}/updates", json={"overrides": {"allocator.signal_range": 0.6}})
        assert early.status_code == 200 and early.json()["sent"], early.text
        client.post(f"/api/jobs/{waiting['id']}/cancel")
        wait_ended(client, waiting["id"], timeout=60)

        fired = submit(client, {**LONG, "overrides": {**by_range, "allocator.signal_range": 1000.0}})
        wait_progress(client, fired["id"])
        for overrides in ({"allocator.signal_range": 5.0}, {"allocator.trigger": "time", "fttsmc.k1": 0.5}):
            refused = client.post(f"/api/jobs/{fired['id']}/updates", json={"overrides": overrides})
            assert refused.status_code == 422, refused.text
            (error,) = refused.json()["detail"]
            field = next(iter(overrides))
            assert error["loc"][-1] == field and "already started" in error["msg"], error
        still = client.post(f"/api/jobs/{fired['id']}/updates", json={"overrides": {"fttsmc.k1": 0.5}})
        assert still.status_code == 200 and still.json()["sent"], still.text
        beyond = (still.json()["k_next"] + 10) / 3000  # the edit's sample of the 3000 has run
        wait_until(lambda: client.get(f"/api/jobs/{fired['id']}").json()["progress"] > beyond, 60, "the edit to apply")
        client.post(f"/api/jobs/{fired['id']}/cancel")
        wait_ended(client, fired["id"], timeout=60)
        kinds = [e["kind"] for e in events(client, fired["id"])]
        assert "update_needs_restart" not in kinds, f"a refused edit reached the job: {kinds}"
        assert kinds.count("config_updated") == 1 and "signal_range_entered" in kinds, kinds
