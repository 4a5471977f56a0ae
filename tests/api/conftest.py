"""The real job service (lifespan, worker processes, database) on a temporary data dir, once on
SQLite and once on PostgreSQL (see tests/conftest.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.config.loader import load_config
from app.prepare import prepare
from tests.support import make_client, new_database_url


@pytest.fixture(scope="session", autouse=True)
def native_libraries() -> None:
    """The native libraries of the scenarios these tests run, compiled into the disk cache before
    any test waits for a job: a cold compile took 36 s on a loaded 2-core AMD EPYC, most of the 60 s
    a test gives a job to make progress; the workers then load them."""
    for preset in ("case2", "case1"):
        prepare(load_config(preset))


@pytest.fixture(scope="module")
def client(
    request: pytest.FixtureRequest, database: str, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[TestClient]:
    """One service shared by the tests of a module (starting workers costs a few seconds)."""
    url = new_database_url(request, database)
    with make_client(tmp_path_factory.mktemp("data"), database_url=url) as c:
        yield c
