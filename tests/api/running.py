"""A job manager on its own (no executor) over a fresh database, with one job stored as running."""

from __future__ import annotations

from app.api.db import Database, JobRow, utcnow
from app.api.manager import JobManager
from app.api.settings import Settings
from app.api.storage import ResultStore


def running_job(tmp_path, job_id, config):
    """``(manager, database, row)``: the manager, its database in ``tmp_path`` (a Path) and job
    ``job_id`` of ``config`` (a config dict), running with its stream open (untyped, as the tests that
    call it: the settings are built from the environment)."""
    db = Database(f"sqlite:///{tmp_path / 'jobs.db'}")
    db.upgrade()
    manager = JobManager(Settings(data_dir=tmp_path), db, ResultStore(tmp_path / "jobs"), executor=None)
    row = JobRow(
        id=job_id,
        status="running",
        created_at=utcnow(),
        progress=0.0,
        reason="",
        request={},
        config=config,
        figures=False,
    )
    with db.session() as session, session.begin():
        session.add(row)
    manager.running.add(row.id)
    manager._enqueue(row.id)  # its stream
    return manager, db, row
