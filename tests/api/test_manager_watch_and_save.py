"""The job manager tells a running job when a client starts or stops watching it, and writes what the
workers report in few transactions: the running jobs' start and progress together, a job's end (its
events in one statement) at once."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi import WebSocketDisconnect
from sqlalchemy import func, select

from app.api.db import Database, EventRow, JobRow, utcnow
from app.api.manager import JobManager
from app.api.settings import Settings
from app.api.storage import ResultStore
from app.api.streams import JobStream
from app.api.worker import JobSpec
from app.config.loader import config_to_dict, load_config
from app.messages import Event, Outcome
from tests.support import LONG, make_client, submit, wait_progress, wait_until

ON_BOTH_DATABASES = True  # the batched writes are plain UPDATE and INSERT statements: on either database
CONFIG = config_to_dict(load_config("case1", {"duration": 0.1}))


class RecordingExecutor:
    """Takes jobs and records what the manager tells it; runs nothing."""

    name = "recording"

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.calls: list[tuple[str, str, Any]] = []

    def submit(self, spec: JobSpec) -> None:
        self.calls.append(("submit", spec.job_id, None))

    def watch(self, job_id: str, watched: bool) -> None:
        self.calls.append(("watch", job_id, watched))


def frame(t):
    """A frame of which only the time matters here."""
    return {"type": "frame", "t": t}


def manager_with_jobs(tmp_path, database_url, n, capacity=1):
    """A manager on a fresh database holding ``n`` queued jobs, with a :class:`RecordingExecutor`."""
    db = Database(database_url or f"sqlite:///{tmp_path / 'jobs.db'}")
    db.upgrade()
    executor = RecordingExecutor(capacity)
    manager = JobManager(Settings(data_dir=tmp_path), db, ResultStore(tmp_path / "jobs"), executor)
    rows = [
        JobRow(id=f"{i:032x}", status="queued", created_at=utcnow(), request={}, config=CONFIG, figures=False)
        for i in range(n)
    ]
    with db.session() as session, session.begin():
        session.add_all(rows)
    for row in rows:
        manager._enqueue(row.id)
    return manager, executor


def stored(manager, job_id):
    with manager.db.session() as session:
        row = session.get(JobRow, job_id)
        assert row is not None
        return row


def test_a_stream_calls_its_owner_when_its_first_client_comes_and_its_last_goes():
    seen: list[bool] = []
    stream = JobStream(100, on_watch=seen.append)
    first, second = stream.subscribe(), stream.subscribe()
    assert seen == [True] and stream.watched, "once, for the first client"
    stream.unsubscribe(first)
    assert seen == [True], "a client is still there"
    stream.unsubscribe(second)
    stream.unsubscribe(second)
    assert seen == [True, False] and not stream.watched, "once, when the last one left"


def test_a_batch_goes_into_the_history_in_order_and_only_its_newest_frame_is_offered():
    stream = JobStream(100)
    client = stream.subscribe()
    stream.publish(frame(0.3), 0.5, [frame(0.1), frame(0.2)])
    assert [f["t"] for f in stream.history] == [0.1, 0.2, 0.3]
    assert client.latest is not None and client.latest["t"] == 0.3


def test_a_long_batch_is_thinned_to_the_history_limit_keeping_both_ends():
    stream = JobStream(10)
    stream.publish(frame(99.0), 1.0, [frame(float(t)) for t in range(99)])
    times = [f["t"] for f in stream.history]
    assert len(times) <= 10 and times[0] == 0.0 and times[-1] == 99.0 and times == sorted(times), times


def test_the_worker_hears_of_each_client_of_a_running_job(tmp_path, database_url):
    manager, executor = manager_with_jobs(tmp_path, database_url, 2)
    manager._dispatch()
    running, queued = f"{0:032x}", f"{1:032x}"
    assert executor.calls == [("submit", running, None)]
    client = manager.streams[running].subscribe()
    early = manager.streams[queued].subscribe()  # a client of a job that waits: told once it runs
    manager.streams[running].unsubscribe(client)
    assert executor.calls[1:] == [("watch", running, True), ("watch", running, False)]
    manager._finish(running, finished())
    assert executor.calls[3:] == [("submit", queued, None), ("watch", queued, True)], executor.calls
    assert early.final is None


def finished(events: int = 0) -> Outcome:
    return {
        "status": "succeeded",
        "reason": "",
        "metrics": {"samples": 10},
        "events": [Event(k=k, t=k * 0.01, kind="hmpc_fallback", detail=f"event {k}") for k in range(events)],
        "version": "test",
        "edits": [],
    }


def test_reports_are_written_together_once_a_pass_and_an_end_at_once(tmp_path, database_url):
    manager, _ = manager_with_jobs(tmp_path, database_url, 2, capacity=2)
    manager._dispatch()
    first, second = f"{0:032x}", f"{1:032x}"
    for job_id, share in ((first, 0.25), (second, 0.5)):
        manager._handle({"kind": "started", "job": job_id})
        manager._handle({"kind": "progress", "job": job_id, "progress": share, "frame": frame(0.0), "earlier": []})
    assert stored(manager, first).progress == 0.0, "not written at each report"
    manager._save_unsaved()
    assert (stored(manager, first).progress, stored(manager, second).progress) == (0.25, 0.5)
    started = stored(manager, second).started_at

    manager._handle({"kind": "progress", "job": second, "progress": 0.75, "frame": frame(0.1), "earlier": []})
    manager._finish(second, finished(events=300))
    row = stored(manager, second)
    assert row.status == "succeeded" and row.progress == 1.0 and row.started_at == started and row.finished_at
    with manager.db.session() as session:
        count = session.scalar(select(func.count()).select_from(EventRow).where(EventRow.job_id == second))
        details = session.scalars(select(EventRow.detail).where(EventRow.job_id == second).order_by(EventRow.k))
        assert count == 300 and list(details)[:2] == ["event 0", "event 1"]
    manager._save_unsaved()
    assert stored(manager, second).progress == 1.0, "an ended job's last report is not written over its end"


@pytest.mark.timeout(120)
def test_a_websocket_client_makes_the_worker_stream_and_leaving_makes_it_batch_again(tmp_path):
    with make_client(tmp_path, workers=1) as client:
        manager = client.app.state.manager
        handled: list[dict] = []
        handle = manager._handle

        def record(message):
            handled.append(message)
            handle(message)

        manager._handle = record
        job = submit(client, LONG)
        wait_progress(client, job["id"])

        def reports_since(count: int) -> list[dict]:
            return [m for m in handled[count:] if m["kind"] == "progress"]

        wait_until(lambda: any(m["earlier"] for m in reports_since(0)), 30, "a batch while nobody watches")
        with client.websocket_connect(f"/ws/jobs/{job['id']}?rate=50&replay=0") as ws:
            ws.receive_json()
            mark = len(handled)
            wait_until(lambda: len(reports_since(mark)) >= 20, 30, "frames while a client watches")
            assert all(m["earlier"] == [] for m in reports_since(mark + 5)), "each frame at once"
            ws.send_text("bye")  # the server closes the socket (closing it here mid-stream races TestClient)
            with pytest.raises(WebSocketDisconnect):
                while True:
                    ws.receive_json()
        mark = len(handled)
        wait_until(lambda: any(m["earlier"] for m in reports_since(mark)), 30, "batches again once it left")
        client.post(f"/api/jobs/{job['id']}/cancel")
