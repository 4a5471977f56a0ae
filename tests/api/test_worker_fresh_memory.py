"""A service worker process (app.api.executors) runs job after job: each equals, to the bit, the
same job run first in a fresh worker (app.sim.fresh: no solver memory carries over)."""

from __future__ import annotations

import asyncio
import queue
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from numpy.typing import NDArray

from app.api.executors import LocalExecutor
from app.api.worker import JobSpec
from app.config.loader import config_to_dict, load_config

JOB_S = 120.0  # a job's wait at most (three 2 s qpOASES runs take about a second each)


def stored_logs(out_dir: Path) -> dict[str, NDArray[np.float64]]:
    """The job's numeric time series without the wall-clock columns (solve and step times)."""
    table = pq.read_table(out_dir / "timeseries.parquet")
    return {c: table[c].to_numpy() for c in table.column_names if "_ms" not in c and c != "phase"}


@pytest.mark.slow
def test_jobs_in_turn_in_one_worker_equal_its_first(tmp_path):
    """qpOASES hot starts from the working set its last solve left: without fresh memory the second
    job differed from the first from its second sample on."""
    config = config_to_dict(load_config("case2", {"solver.name": "qpoases", "duration": 2.0}))
    reports: queue.Queue[dict[str, object]] = queue.Queue()
    executor = LocalExecutor(1)
    asyncio.run(executor.start(reports.put))
    try:
        for i in range(3):
            executor.submit(JobSpec(f"job{i}", config, str(tmp_path / f"job{i}"), False, 1.0))
            while (message := reports.get(timeout=JOB_S))["kind"] != "finished":
                pass
            assert message["outcome"]["status"] == "succeeded", message["outcome"]["reason"]
    finally:
        asyncio.run(executor.stop())
    first, *later = (stored_logs(tmp_path / f"job{i}") for i in range(3))
    assert {"x", "y", "z", "tau_1"} <= set(first), sorted(first)
    for i, columns in enumerate(later, 1):
        differ = [c for c in first if not np.array_equal(columns[c], first[c], equal_nan=True)]
        assert not differ, f"job {i} differs from job 0 in {differ}"
