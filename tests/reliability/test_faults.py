"""Faults: a worker killed mid-run, the server killed with -9 and restarted, results that cannot be
written, a diverging state. Nothing finished is lost or changed; nothing half-written is served."""

from __future__ import annotations

import os
import signal

import psutil
import pytest
from fastapi.testclient import TestClient

from app.api import worker
from app.api.main import create_app
from app.api.settings import Settings
from app.api.worker import JobSpec, run_and_write
from app.config.loader import apply_overrides, config_to_dict, get_preset
from app.report.figures import FIGURES
from tests.probe import LONG, SHORT, ServiceProcess, sha256_tree, wait_until
from tests.support import wait_ended

pytestmark = pytest.mark.timeout(150)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)
MEDIUM = {**SHORT, "overrides": {"duration": 3.0}}


def test_killed_worker_fails_its_job_and_the_other_carries_on(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, workers=2))) as client:
        victim = client.post("/api/jobs", json=LONG).json()
        other = client.post("/api/jobs", json=MEDIUM).json()
        executor = client.app.state.manager.executor
        wait_until(lambda: client.get(f"/api/jobs/{victim['id']}").json()["progress"] > 0.02, 60, "the victim to run")
        (slot,) = [s for s in executor._slots if s.job == victim["id"]]
        os.kill(slot.process.pid, signal.SIGKILL)

        failed = wait_ended(client, victim["id"], 30)
        assert failed["status"] == "failed" and "worker process died (exit code -9)" in failed["reason"], failed
        (lost,) = [
            e for e in client.get(f"/api/jobs/{victim['id']}/events").json()["data"] if e["kind"] == "worker_lost"
        ]
        assert f"process {slot.process.pid} died (killed by SIGKILL)" in lost["detail"], lost
        assert "not re-run" in lost["detail"] and lost["t"] > 0 and lost["k"] > 0, "recorded with how far it got"
        done = wait_ended(client, other["id"], 60)
        assert done["status"] == "succeeded", f"the concurrent job did not carry on: {done}"
        assert client.get(f"/api/jobs/{victim['id']}/timeseries").status_code == 404, "no result of a killed run"
        wait_until(lambda: all(s.process.is_alive() for s in executor._slots), 15, "a replacement worker")
        assert wait_ended(client, client.post("/api/jobs", json=SHORT).json()["id"])["status"] == "succeeded"


@pytest.mark.slow
def test_kill_9_the_server_and_restart(tmp_path, database_url):
    data = tmp_path / "data"
    server = ServiceProcess(data, workers=1, extra=["--database-url", database_url] if database_url else [])
    try:
        server.start()
        finished = [server.submit({**SHORT, "figures": True}), server.submit(SHORT)]
        for job in finished:
            assert server.wait_ended(job["id"], 90)["status"] == "succeeded"
        figures = data / "jobs" / finished[0]["id"] / "figures"  # rendered after the job succeeded
        wait_until(lambda: len(list(figures.glob("*.png"))) == len(FIGURES), 90, "the figures")
        hashes = {job["id"]: sha256_tree(data / "jobs" / job["id"]) for job in finished}
        assert any(name.startswith("figures/") for name in hashes[finished[0]["id"]]), "figures were written"
        records = {job["id"]: server.job(job["id"]) for job in finished}

        running = server.submit(LONG)
        queued = [server.submit(SHORT), server.submit(SHORT)]
        server.wait_progress(running["id"])
        orphans = server.kill9()
        assert orphans, "the server had worker processes"
        wait_until(
            lambda: (
                not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in orphans)
            ),
            10,
            "the orphaned workers to exit",
        )

        recovery_s = server.start()
        assert recovery_s < 60
        for job_id, before in hashes.items():
            assert sha256_tree(data / "jobs" / job_id) == before, f"the files of finished job {job_id} changed"
            again = server.job(job_id)
            assert (again["status"], again["metrics"], again["finished_at"]) == (
                records[job_id]["status"],
                records[job_id]["metrics"],
                records[job_id]["finished_at"],
            )
            assert server.http.get(f"/api/jobs/{job_id}/timeseries", params={"every": 10}).status_code == 200
        interrupted = server.job(running["id"])
        assert interrupted["status"] == "interrupted" and "rerun" in interrupted["reason"], interrupted
        for job in queued:
            assert server.wait_ended(job["id"], 90)["status"] == "succeeded", "a queued job runs after the restart"
        listed = {j["id"] for j in server.http.get("/api/jobs", params={"limit": 500}).json()["data"]}
        assert {j["id"] for j in [*finished, running, *queued]} <= listed, "a job was lost"
        assert not list((data / "jobs").glob("*.partial")), "a partial result folder was left behind"
    finally:
        server.close()


def test_results_that_cannot_be_written_fail_cleanly(tmp_path, monkeypatch):
    """In the worker itself: the writer dies after one file; the job fails and its folder never appears."""
    out = tmp_path / "jobs" / ("ab" * 16)
    real_write_run = worker.write_run

    def write_one_then_fail(result, folder, **options):
        real_write_run(result, folder, **options)  # every file written ...
        raise OSError(28, "No space left on device")  # ... then the disk is full

    monkeypatch.setattr(worker, "write_run", write_one_then_fail)
    config = config_to_dict(apply_overrides(get_preset("case2"), {"duration": 0.2}))
    outcome = run_and_write(JobSpec("ab" * 16, config, str(out), False, 10.0), lambda m: None, lambda: False)
    assert outcome["status"] == "failed" and "No space left on device" in outcome["reason"], outcome
    assert not out.exists() and not list(out.parent.glob("*")), "a half-written result was left to serve"


def test_unwritable_result_folder_end_to_end(service: ServiceProcess):
    """A file sits where the job's folder must go (root ignores permissions, so no chmod)."""
    job = service.submit({**SHORT, "overrides": {"duration": 2.0}})
    blocker = service.data_dir / "jobs" / job["id"]
    blocker.write_bytes(b"not a folder")
    failed = service.wait_ended(job["id"])
    assert failed["status"] == "failed" and "writing results failed" in failed["reason"], failed
    for path in ("timeseries", "figures/path_3d.png"):
        assert service.http.get(f"/api/jobs/{job['id']}/{path}").status_code == 404, path
    assert service.http.get(f"/api/jobs/{job['id']}/figures").json()["count"] == 0
    assert not list(service.data_dir.joinpath("jobs").glob("*.partial"))
    blocker.unlink()
    assert service.wait_ended(service.submit(SHORT)["id"])["status"] == "succeeded"


def test_diverging_state_stops_with_its_reason(service: ServiceProcess):
    job = service.submit({**SHORT, "overrides": {"fttsmc.C1": 10000, "fttsmc.C2": 10000}})
    ended = service.wait_ended(job["id"])
    assert ended["status"] == "failed" and ended["reason"].startswith("state diverged"), ended
    assert ended["metrics"] is not None, "the samples up to the divergence are kept"
    assert service.http.get(f"/api/jobs/{job['id']}/timeseries").status_code == 200
    assert service.http.get("/api/health").json()["status"] == "ok"
