"""The real job service (lifespan, worker processes, SQLite file) on a temporary data dir."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.api.settings import Settings

SHORT = {"preset": "case2", "overrides": {"duration": 0.5}, "figures": False}  # about 1 s of work
# paced, so that it lasts at least 10 s however fast the machine computes: time to act mid-run
LONG = {"preset": "case2", "overrides": {"duration": 60.0}, "figures": False, "pace": 6.0}
ENDED = ("succeeded", "failed", "cancelled", "interrupted")


def make_client(data_dir: Path, **settings: Any) -> TestClient:
    """A client of a fresh app on ``data_dir``; use it as a context manager so the lifespan runs."""
    return TestClient(create_app(Settings(data_dir=data_dir, **{"workers": 2, **settings})))


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One service shared by the tests of a module (starting workers costs a few seconds)."""
    with make_client(tmp_path_factory.mktemp("data")) as c:
        yield c


def wait_until(predicate: Callable[[], Any], timeout: float, what: str) -> Any:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def wait_ended(client: TestClient, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
    """The job once it has ended."""

    def ended() -> dict[str, Any] | None:
        job = client.get(f"/api/jobs/{job_id}").json()
        return job if job["status"] in ENDED else None

    return wait_until(ended, timeout, f"job {job_id} to end")


def wait_progress(client: TestClient, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
    """The job once it is running and has computed some samples."""

    def started() -> dict[str, Any] | None:
        job = client.get(f"/api/jobs/{job_id}").json()
        assert job["status"] in ("queued", "running"), f"job ended before it could be caught mid-run: {job}"
        return job if job["status"] == "running" and job["progress"] > 0 else None

    return wait_until(started, timeout, f"job {job_id} to make progress")


def submit(client: TestClient, body: dict[str, Any]) -> dict[str, Any]:
    response = client.post("/api/jobs", json=body)
    assert response.status_code == 202, response.text
    return response.json()
