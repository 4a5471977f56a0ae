"""`serve` end to end: a real uvicorn server process on 127.0.0.1, HTTP and websocket clients."""

from __future__ import annotations

import json
import signal
import subprocess

import httpx
import pytest
from conftest import SHORT, wait_until
from websockets.sync.client import connect

from app.api.probe import free_port, uuv_command

pytestmark = pytest.mark.timeout(90)


def test_serve_runs_a_job_and_stops_cleanly(tmp_path):
    port = free_port()
    server = subprocess.Popen(
        [
            *uuv_command(),
            "serve",
            "--port",
            str(port),
            "--data-dir",
            str(tmp_path),
            "--workers",
            "1",
            "--scene-port",
            str(free_port()),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:

        def healthy() -> bool:
            try:
                return httpx.get(f"{base}/api/health", timeout=1).status_code == 200
            except httpx.TransportError:
                return False

        wait_until(healthy, 30, "the server to answer")
        assert httpx.get(f"{base}/docs").status_code == 200
        job = httpx.post(f"{base}/api/jobs", json=SHORT).json()
        with connect(f"ws://127.0.0.1:{port}/ws/jobs/{job['id']}", open_timeout=10) as ws:
            messages = [json.loads(ws.recv(timeout=30))]
            while messages[-1]["type"] != "final":
                messages.append(json.loads(ws.recv(timeout=30)))
        assert messages[-1]["status"] == "succeeded" and len(messages) > 1
    finally:
        server.send_signal(signal.SIGINT)
        try:
            output, _ = server.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            output, _ = server.communicate()
    assert server.returncode == 0, output
    assert (tmp_path / "jobs.db").is_file()


def test_serve_rejects_dask_without_scheduler(tmp_path):
    done = subprocess.run(
        [*uuv_command(), "serve", "--executor", "dask", "--data-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 2 and "--scheduler" in done.stdout + done.stderr
