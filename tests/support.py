"""What the tests share besides fixtures: scenario bodies, the in-process client, waits and checks.

Fixtures stay in the ``conftest.py`` files and build on this module; tests import from here (never
from a ``conftest``), so any subset of the suite collects on its own. Servers in subprocesses start
through :class:`tests.probe.ServiceProcess`, the one launcher.

Outcomes and rounding. Some runs are chaotic (case2's frozen-J run, case2-ltv's docking at 16 s):
what they come to is decided by the last bits of the rounding, so by the CPU. A test that asserts
what a run came to (a verdict, a settling time, an error band, a count of events) is marked
``@pytest.mark.outcome``; ``make test`` runs the marked tests a second time with ``UUV_PERTURB=1e-9``
(app/config/environment.py: every run of that process starts 1e-9 m off its pose, and its record
says so), so an outcome that holds only on this machine's rounding fails here. Such a test uses a
run whose outcome holds with margin (check it with ``UUV_PERTURB=1e-12``, ``1e-9``, ``1e-7``: ``UUV_PERTURB=1e-9
pytest -m outcome tests/sim/test_x.py``); where the point is a sensitive run, it asserts what holds on
every path (the approach, not the lag; a band, not a value). Equalities between two evaluations of
one config (fused and step by step, a rerun to the bit) hold under any perturbation and need no
mark. A test comparing a run against a value stored outside the process must give
``initial.perturbation`` itself.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.api.settings import Settings
from app.messages import ACTIVE, ENDED
from tests.probe import LONG, SHORT, wait_until

__all__ = ["ENDED", "LONG", "SHORT", "make_client", "submit", "wait_ended", "wait_progress", "wait_until"]

CHROMIUM = Path("/usr/bin/chromium")  # Debian's; Playwright never downloads a browser here
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


DATABASES = ("sqlite", "postgresql")  # what the storage tests run on (see tests/conftest.py)


def new_database_url(request: pytest.FixtureRequest, kind: str) -> str | None:
    """A fresh database of ``kind``: ``None`` (SQLite in the data dir), or a new PostgreSQL database
    in the session's throwaway cluster."""
    if kind == "sqlite":
        return None
    cluster = request.getfixturevalue("postgres_cluster")
    url: str = cluster.create_database()
    return url


def make_client(data_dir: Path, **settings: Any) -> TestClient:
    """A client of a fresh app on ``data_dir``; use it as a context manager so the lifespan runs."""
    return TestClient(create_app(Settings(data_dir=data_dir, **{"workers": 2, **settings})))


def submit(client: TestClient, body: dict[str, Any]) -> dict[str, Any]:
    """POST a job; its answer (fails the test unless accepted)."""
    response = client.post("/api/jobs", json=body)
    assert response.status_code == 202, response.text
    job: dict[str, Any] = response.json()
    return job


def wait_ended(client: TestClient, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
    """The job once it has ended."""

    def ended() -> dict[str, Any] | None:
        job: dict[str, Any] = client.get(f"/api/jobs/{job_id}").json()
        return job if job["status"] in ENDED else None

    result: dict[str, Any] = wait_until(ended, timeout, f"job {job_id} to end")
    return result


def wait_progress(client: TestClient, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
    """The job once it is running and has computed some samples."""

    def started() -> dict[str, Any] | None:
        job: dict[str, Any] = client.get(f"/api/jobs/{job_id}").json()
        assert job["status"] in ACTIVE, f"job ended before it could be caught mid-run: {job}"
        return job if job["status"] == "running" and job["progress"] > 0 else None

    result: dict[str, Any] = wait_until(started, timeout, f"job {job_id} to make progress")
    return result


def missing(what: str) -> None:
    """Skip a test whose system dependency is absent (fail in CI, where `make test` installs it)."""
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing; `make test` installs it")
    pytest.skip(f"{what} is missing (make test installs it)")


def assert_not_blank(path: Path, min_std: float = 12.0) -> None:
    """The screenshot has content: its pixel values vary (a blank page has std close to 0)."""
    from PIL import Image

    pixels = np.asarray(Image.open(path).convert("L"), dtype=np.float64)
    assert pixels.std() > min_std, f"{path.name} looks blank: pixel std {pixels.std():.1f} <= {min_std}"
    assert len(np.unique(pixels)) > 32, f"{path.name} has only {len(np.unique(pixels))} grey levels"
