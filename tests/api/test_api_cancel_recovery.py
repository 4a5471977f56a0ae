"""Cancelling, restart recovery (interrupted and queued jobs), re-running, and a worker that dies,
on SQLite and on PostgreSQL."""

from __future__ import annotations

import os
import signal

import pytest
from sqlalchemy import update

from app.api.db import JobRow, make_engine
from app.api.settings import Settings
from tests.support import LONG, SHORT, make_client, submit, wait_ended, wait_progress, wait_until

pytestmark = pytest.mark.timeout(150)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)


def test_cancel_running_and_queued(tmp_path, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        running = submit(client, LONG)
        queued = submit(client, SHORT)
        wait_progress(client, running["id"])

        answer = client.post(f"/api/jobs/{queued['id']}/cancel")
        assert answer.status_code == 202 and answer.json()["status"] == "cancelled"
        assert client.post(f"/api/jobs/{running['id']}/cancel").status_code == 202

        stopped = wait_ended(client, running["id"], timeout=30)
        assert stopped["status"] == "cancelled", stopped
        assert 0 < stopped["progress"] < 1, f"cancelled mid-run, yet progress is {stopped['progress']}"
        assert stopped["metrics"]["samples"] < 6000
        partial = client.get(f"/api/jobs/{running['id']}/timeseries", params={"every": 100}).json()
        assert 0 < partial["count"] < 60, "a cancelled run keeps what it computed"
        assert client.get(f"/api/jobs/{queued['id']}").json()["started_at"] is None
        assert client.post(f"/api/jobs/{running['id']}/cancel").status_code == 409

        # the worker is free again: the next job runs
        assert wait_ended(client, submit(client, SHORT)["id"])["status"] == "succeeded"


def test_restart_recovery(tmp_path, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        running = submit(client, LONG)
        queued = submit(client, SHORT)
        wait_progress(client, running["id"])
    # a graceful stop marks the running job interrupted; leave it "running", as a killed server would
    engine = make_engine(Settings(data_dir=tmp_path, database_url=database_url).resolved_database_url)
    with engine.begin() as conn:
        rows = {r.id: r for r in conn.execute(JobRow.__table__.select())}
        assert rows[running["id"]].status == "interrupted" and rows[queued["id"]].status == "queued"
        conn.execute(update(JobRow).where(JobRow.id == running["id"]).values(status="running", reason=""))
    engine.dispose()

    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        job = client.get(f"/api/jobs/{running['id']}").json()
        assert job["status"] == "interrupted" and "rerun" in job["reason"], job
        assert wait_ended(client, queued["id"])["status"] == "succeeded", "a queued job runs after a restart"

        rerun = client.post(f"/api/jobs/{running['id']}/rerun")
        assert rerun.status_code == 202, rerun.text
        again = rerun.json()
        assert again["id"] != running["id"] and again["rerun_of"] == running["id"], again
        assert client.post(f"/api/jobs/{again['id']}/rerun").status_code == 409, "an active job cannot be re-run"
        done = wait_ended(client, again["id"])
        assert done["status"] == "succeeded" and done["progress"] == 1.0, done
        assert done["metrics"]["samples"] == 6000
        original = client.get(f"/api/jobs/{running['id']}").json()
        assert original["status"] == "interrupted" and original["reruns"] == [again["id"]], original


def test_worker_crash_fails_only_its_job(tmp_path, database_url):
    with make_client(tmp_path, workers=1, database_url=database_url) as client:
        victim = submit(client, LONG)
        wait_progress(client, victim["id"])
        executor = client.app.state.manager.executor
        (slot,) = executor._slots
        os.kill(slot.process.pid, signal.SIGKILL)

        failed = wait_ended(client, victim["id"], timeout=30)
        assert failed["status"] == "failed" and "worker process died" in failed["reason"], failed
        wait_until(lambda: executor._slots[0].process.is_alive(), 10, "a replacement worker")
        assert wait_ended(client, submit(client, SHORT)["id"])["status"] == "succeeded"


def test_full_queue_answers_429(tmp_path, database_url):
    with make_client(tmp_path, workers=1, max_queue=1, database_url=database_url) as client:
        running = submit(client, LONG)
        queued = submit(client, SHORT)
        full = client.post("/api/jobs", json=SHORT)
        assert full.status_code == 429 and "queue is full" in full.json()["detail"], full.text
        assert int(full.headers["retry-after"]) > 0
        too_many = client.post(
            "/api/sweeps",
            json={"preset": "case2", "mode": "grid", "parameters": [{"field": "pmpc.Np", "values": [10, 20]}]},
        )
        assert too_many.status_code == 429
        for job in (queued, running):
            assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 202
        assert client.delete(f"/api/jobs/{running['id']}").status_code in (204, 409)
