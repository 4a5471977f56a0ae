"""The two databases the service runs on: SQLite in the data dir, and PostgreSQL in a throwaway
cluster this test session starts (app/api/pgcluster.py: Debian's binaries, a free loopback port,
run as the ``postgres`` system user when the tests run as root) and stops at its end.

A test asks for ``database_url`` (a fresh, empty database of each kind in turn: ``None`` means the
default SQLite file of the data dir); a module-scoped fixture asks for ``database`` and calls
:func:`tests.support.new_database_url` itself. Only the modules that set ``ON_BOTH_DATABASES``
run on PostgreSQL too.

The marker ``outcome`` (pyproject.toml) marks a test asserting what a run came to: ``make test`` runs
those again under ``UUV_PERTURB=1e-9`` (tests/support.py says what that asks of a test).
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from hypothesis import settings

from tests.pgcluster import NOT_INSTALLED, ThrowawayCluster
from tests.support import DATABASES, missing, new_database_url

# Property tests hold on any machine: no deadline per example (a loaded 2-core machine runs one 5-8x
# slower than another), and in CI the same examples every run (a failure there is a finding to
# reproduce, never a draw of luck).
settings.register_profile("suite", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "suite")


@pytest.fixture(scope="session")
def postgres_cluster() -> Iterator[ThrowawayCluster]:
    try:
        cluster = ThrowawayCluster()
    except FileNotFoundError:
        missing(NOT_INSTALLED)
    with cluster:
        yield cluster


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """A module whose tests are about what is stored (``ON_BOTH_DATABASES = True``) runs on each
    database in turn; the others on SQLite only (PostgreSQL would double their time and test nothing
    more)."""
    if "database" in metafunc.fixturenames:
        kinds = DATABASES if getattr(metafunc.module, "ON_BOTH_DATABASES", False) else DATABASES[:1]
        metafunc.parametrize("database", kinds, indirect=True, scope="module")


@pytest.fixture(scope="module")
def database(request: pytest.FixtureRequest) -> str:
    """``sqlite`` or ``postgresql``: a module's tests run on each in turn (see above)."""
    kind: str = request.param
    return kind


@pytest.fixture()
def database_url(request: pytest.FixtureRequest, database: str) -> str | None:
    """A fresh database of the kind under test (``None``: SQLite in the test's data dir)."""
    return new_database_url(request, database)
