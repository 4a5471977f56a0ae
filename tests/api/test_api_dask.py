"""The Dask executor on a real distributed.LocalCluster (loopback only): jobs, frames, cancel."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from tests.support import LONG, SHORT, make_client, submit, wait_ended, wait_progress, wait_until

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.timeout(180)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, host="127.0.0.1", dashboard_address=None, memory_limit="1GiB"
    ) as local:
        yield local


def test_dask_jobs_stream_and_cancel(cluster, tmp_path, database_url):
    with make_client(
        tmp_path, executor="dask", scheduler=cluster.scheduler_address, workers=2, database_url=database_url
    ) as client:
        assert client.get("/api/health").json()["executor"] == "dask"
        job = submit(client, SHORT)
        with client.websocket_connect(f"/ws/jobs/{job['id']}") as ws:
            messages = []
            while not messages or messages[-1]["type"] != "final":
                messages.append(ws.receive_json())
        assert messages[-1]["status"] == "succeeded", messages[-1]
        assert len(messages) > 1 and messages[-2]["type"] == "frame" and messages[-2]["t"] == pytest.approx(0.49)
        done = wait_ended(client, job["id"])
        assert done["status"] == "succeeded" and done["started_at"] is not None
        assert client.get(f"/api/jobs/{job['id']}/timeseries", params={"every": 10}).json()["count"] == 5

        long = submit(client, LONG)
        wait_progress(client, long["id"])
        assert client.post(f"/api/jobs/{long['id']}/cancel").status_code == 202
        stopped = wait_ended(client, long["id"], timeout=30)
        assert stopped["status"] == "cancelled" and 0 < stopped["progress"] < 1, stopped


def test_dask_sweep(cluster, tmp_path, database_url):
    with make_client(
        tmp_path, executor="dask", scheduler=cluster.scheduler_address, workers=2, database_url=database_url
    ) as client:
        body = {
            "preset": "case2",
            "overrides": {"duration": 0.3},
            "mode": "grid",
            "parameters": [{"field": "pmpc.Np", "values": [10, 20, 30]}],
        }
        sweep = client.post("/api/sweeps", json=body).json()
        jobs = [wait_ended(client, row["job_id"]) for row in sweep["table"]["rows"]]
        assert [j["status"] for j in jobs] == ["succeeded"] * 3, [j["reason"] for j in jobs]
        table = client.get(f"/api/sweeps/{sweep['id']}").json()
        assert table["status"] == "done" and table["table"]["summary"]["final_error_m"]["count"] == 3


def test_a_dask_task_hears_when_a_client_watches_its_job(cluster, tmp_path, database_url):
    """The executor raises the job's watch event while a websocket client follows it, and lowers it
    once the client has gone (the task polls it, with its cancel event)."""
    from fastapi import WebSocketDisconnect

    with (
        make_client(
            tmp_path, executor="dask", scheduler=cluster.scheduler_address, workers=2, database_url=database_url
        ) as client,
        distributed.Client(cluster) as dask,
    ):
        job = submit(client, LONG)
        wait_progress(client, job["id"])
        event = distributed.Event(f"uuv-watch-{job['id']}", client=dask)
        assert not event.is_set(), "nobody watches yet"
        with client.websocket_connect(f"/ws/jobs/{job['id']}?replay=0") as ws:
            ws.receive_json()
            wait_until(event.is_set, 30, "the watch event while a client follows the job")
            ws.send_text("bye")  # the server closes the socket
            with pytest.raises(WebSocketDisconnect):
                while True:
                    ws.receive_json()
        wait_until(lambda: not event.is_set(), 30, "the watch event lowered once the client left")
        client.post(f"/api/jobs/{job['id']}/cancel")
        assert wait_ended(client, job["id"], timeout=30)["status"] == "cancelled"
