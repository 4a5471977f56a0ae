"""Retention: ``--keep-days N`` deletes ended jobs (records, events, files) that ended more than N days
ago, at start and then hourly; newer jobs, and jobs still queued or running, are kept."""

from __future__ import annotations

from datetime import timedelta

from app.api import cli
from app.api.db import ComparisonRow, JobRow, utcnow
from tests.reliability.test_security import parse
from tests.support import LONG, SHORT, make_client, submit, wait_ended


def age(client, job_id: str, days: float) -> None:
    with client.app.state.db.session() as session, session.begin():
        session.get(JobRow, job_id).finished_at = utcnow() - timedelta(days=days)


def test_keep_days_prunes_old_ended_jobs_at_start(tmp_path):
    with make_client(tmp_path, workers=1) as client:
        old, recent = submit(client, SHORT), submit(client, SHORT)
        for job in (old, recent):
            assert wait_ended(client, job["id"], 120)["status"] == "succeeded"
        age(client, old["id"], 8)
        age(client, recent["id"], 6)
        assert (tmp_path / "jobs" / old["id"]).is_dir()

    with make_client(tmp_path, workers=1, keep_days=7) as client:
        assert client.get(f"/api/jobs/{old['id']}").status_code == 404, "a job older than --keep-days is kept"
        assert not (tmp_path / "jobs" / old["id"]).exists(), "its files are kept"
        assert client.get(f"/api/jobs/{old['id']}/events").status_code == 404
        assert client.get(f"/api/jobs/{recent['id']}").json()["status"] == "succeeded"
        assert (tmp_path / "jobs" / recent["id"]).is_dir()


def test_prune_keeps_active_jobs_and_drops_emptied_groups(tmp_path):
    with make_client(tmp_path, workers=1) as client:
        manager = client.app.state.manager
        done = submit(client, SHORT)
        wait_ended(client, done["id"], 120)
        with client.app.state.db.session() as session, session.begin():
            session.add(
                ComparisonRow(
                    id="c" * 32, created_at=utcnow() - timedelta(days=30), request={}, controllers=[], metrics=[]
                )
            )
        queued = [submit(client, LONG) for _ in range(3)]  # one running (paced: 10 s at least), two queued
        statuses = [client.get(f"/api/jobs/{job['id']}").json()["status"] for job in queued]
        assert manager.prune(utcnow() + timedelta(days=1)) == 1, f"only the ended job goes (the others: {statuses})"
        for job in queued:
            assert client.get(f"/api/jobs/{job['id']}").status_code == 200
        with client.app.state.db.session() as session:
            assert session.get(ComparisonRow, "c" * 32) is None, "a group with no job left is dropped"
        for job in queued:
            client.post(f"/api/jobs/{job['id']}/cancel")
            assert wait_ended(client, job["id"], 60)["status"] == "cancelled"


def test_keep_days_option(capsys):
    assert cli.settings_from_args(parse("--keep-days", "30")).keep_days == 30
    assert cli.serve_command(parse("--keep-days", "0")) == 2
    assert "keep_days" in capsys.readouterr().err
