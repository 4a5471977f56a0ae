"""`serve` end to end: a real uvicorn server process on 127.0.0.1, HTTP and websocket clients."""

from __future__ import annotations

import json
import subprocess

import pytest
from websockets.sync.client import connect

from app.command import uuv_command
from tests.probe import ServiceProcess, free_port
from tests.support import SHORT

pytestmark = pytest.mark.timeout(90)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)


def test_serve_runs_a_job_and_stops_cleanly(tmp_path, database_url):
    # PostgreSQL by a plain postgresql:// URL here (the other tests pass postgresql+psycopg://)
    plain = database_url and database_url.replace("postgresql+psycopg://", "postgresql://")
    extra = ["--database-url", plain] if plain else []
    server = ServiceProcess(tmp_path / "data", workers=1, scene=True, extra=extra)
    with server:
        assert server.http.get("/docs").status_code == 200
        job = server.submit(SHORT)
        with connect(f"{server.ws_base}/ws/jobs/{job['id']}", open_timeout=10) as ws:
            messages = [json.loads(ws.recv(timeout=30))]
            while messages[-1]["type"] != "final":
                messages.append(json.loads(ws.recv(timeout=30)))
        assert messages[-1]["status"] == "succeeded" and len(messages) > 1
        code = server.stop()
    assert code == 0, server.log()
    assert (tmp_path / "data" / "jobs.db").is_file() == (database_url is None), "the database is where it was asked"
    assert (tmp_path / "data" / "jobs" / job["id"] / "timeseries.parquet").is_file()


def test_serve_rejects_dask_without_scheduler(tmp_path):
    done = subprocess.run(
        [*uuv_command(), "serve", "--executor", "dask", "--data-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert done.returncode == 2 and "--scheduler" in done.stdout + done.stderr


def test_serve_says_when_the_database_cannot_be_opened(tmp_path):
    url = f"postgresql://uuv:s3cret-word@127.0.0.1:{free_port()}/uuv"  # nothing listens there
    done = subprocess.run(
        [*uuv_command(), "serve", "--no-scene", "--data-dir", str(tmp_path), "--database-url", url],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    assert "error: cannot open the database postgresql+psycopg://uuv:***@127.0.0.1" in done.stderr, done.stderr
    assert "s3cret-word" not in done.stdout + done.stderr and "Traceback" not in done.stderr
