"""The real job service (lifespan, worker processes, SQLite file) on a temporary data dir."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from tests.support import make_client


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One service shared by the tests of a module (starting workers costs a few seconds)."""
    with make_client(tmp_path_factory.mktemp("data")) as c:
        yield c
