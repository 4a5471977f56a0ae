"""Real ``uuv serve`` processes on 127.0.0.1 free ports (see app/api/probe.py), shared per module."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.probe import ServiceProcess


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    """A tokenless server with two workers on a fresh data dir."""
    with ServiceProcess(tmp_path_factory.mktemp("service") / "data", workers=2) as server:
        yield server
