"""Worker loss and shutdown, recorded: a Dask worker killed mid-job (the scheduler reschedules the
task; the job's events say so, naming both workers) and SIGTERM to the server with running jobs
(they end ``interrupted`` within :data:`SIGTERM_BOUND_S`, no half-written files). The local worker
killed with -9 is in test_faults.py (the job fails, with a ``worker_lost`` event)."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from typing import Any

import psutil
import pytest

from tests.probe import LONG, ServiceProcess, wait_until
from tests.support import make_client, submit, wait_ended, wait_progress

pytestmark = pytest.mark.timeout(240)
SIGTERM_BOUND_S = 20.0  # docs/reliability.md: uvicorn's 5 s grace, then the workers' 5 s, then the database


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, memory_limit="1GiB"
    ) as local:
        yield local


def test_a_dask_worker_killed_mid_job_is_recorded_as_a_reschedule(cluster, tmp_path):
    from distributed import Client

    with (
        make_client(tmp_path, executor="dask", scheduler=cluster.scheduler_address, workers=2) as client,
        Client(cluster.scheduler_address, timeout=30) as observer,
    ):
        job = submit(client, LONG)
        wait_progress(client, job["id"], timeout=120)
        (lost,) = [w for w, keys in observer.processing().items() if any(job["id"] in str(k) for k in keys)]
        (nanny,) = [n for n in cluster.workers.values() if n.worker_address == lost]
        os.kill(nanny.pid, signal.SIGKILL)

        done = wait_ended(client, job["id"], timeout=180)
        assert done["status"] == "succeeded", f"Dask reschedules a lost worker's task: {done}"
        events = client.get(f"/api/jobs/{job['id']}/events").json()["data"]
        moved = [e for e in events if e["kind"] == "rescheduled"]
        assert moved, f"the reschedule was not recorded: {[e['kind'] for e in events]}"
        assert lost in moved[0]["detail"], moved
        took_over = moved[0]["detail"].split(" rescheduled it on ")[1].split(",")[0]
        assert took_over != lost and took_over.startswith("tcp://127.0.0.1:"), moved


def test_sigterm_interrupts_running_jobs_within_the_bound(tmp_path):
    data = tmp_path / "data"
    server = ServiceProcess(data, workers=2)
    try:
        server.start()
        running = [server.submit(LONG), server.submit(LONG)]
        for job in running:
            server.wait_progress(job["id"], 90)
        assert server.process is not None
        workers = server.worker_pids()
        sent = time.monotonic()
        server.process.send_signal(signal.SIGTERM)
        server.process.wait(SIGTERM_BOUND_S + 10)
        took = time.monotonic() - sent
        assert took <= SIGTERM_BOUND_S, f"the server took {took:.1f} s to stop on SIGTERM"
        server.process = None
        wait_until(
            lambda: (
                not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in workers)
            ),
            10,
            "the workers to exit",
        )
        assert not list((data / "jobs").glob("*.partial")), "a half-written result folder was left"
        for job in running:
            assert not (data / "jobs" / job["id"]).exists(), "an interrupted job left result files"

        server.start()
        for job in running:
            ended = server.job(job["id"])
            assert ended["status"] == "interrupted" and "rerun" in ended["reason"], ended
            assert ended["finished_at"] is not None
    finally:
        server.close()
