"""A job's first run of a configuration in a worker builds native code first: the worker reports how
far (app.prepare), the manager keeps it in the job's public state until the first frame, and a
second run of the same shape reports nothing."""

from __future__ import annotations

from typing import Any

from app import prepare as preparing
from app.api.schemas import JobPublic
from app.api.worker import JobSpec, simulate_job
from app.config.loader import config_to_dict, load_config
from app.messages import WorkerMessage
from app.sim.cache import ProcessCache
from tests.api.running import running_job


def run(cfg: Any) -> list[WorkerMessage]:
    sent: list[WorkerMessage] = []
    simulate_job(JobSpec("job", config_to_dict(cfg), "/nowhere", False, 100.0), sent.append, lambda: False)
    return sent


def test_the_worker_reports_its_native_build_before_the_first_frame(monkeypatch):
    monkeypatch.setattr(preparing, "CACHE", ProcessCache())  # as in a fresh worker process: nothing prepared
    cfg = load_config("case1", {"duration": 0.05})
    sent = run(cfg)
    kinds = [m["kind"] for m in sent]
    reports = [m["status"] for m in sent if m["kind"] == "compiling"]
    assert kinds[0] == "started" and reports, kinds
    last_report = max(i for i, kind in enumerate(kinds) if kind == "compiling")
    assert last_report < kinds.index("progress"), f"every report comes before the first frame: {kinds}"
    total = len(preparing.native_tasks(cfg)) + 1  # and the loop's graphs
    assert reports[0] == {"built": 0, "total": total} and reports[-1] == {"built": total, "total": total}, reports
    built = [r["built"] for r in reports]
    assert built == sorted(built), f"the count only grows: {built}"
    assert [m for m in run(cfg) if m["kind"] == "compiling"] == [], "a shape prepared before reports nothing"


def test_the_manager_shows_the_build_until_the_first_frame(tmp_path):
    manager, _, row = running_job(tmp_path, "a" * 32, config_to_dict(load_config("case1", {"duration": 0.05})))
    manager._handle({"kind": "compiling", "job": row.id, "status": {"built": 2, "total": 7}})
    shown = JobPublic.from_row(row, [], None, manager.compiling.get(row.id))
    assert shown.compiling is not None and (shown.compiling.built, shown.compiling.total) == (2, 7)
    progress = next(m for m in run(load_config("case1", {"duration": 0.02})) if m["kind"] == "progress")
    manager._handle({**progress, "job": row.id})
    assert manager.compiling.get(row.id) is None, "the first frame ends the compile status"
