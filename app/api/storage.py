"""Result files of jobs: one folder per job under ``<data_dir>/jobs/<id>/``.

The files are written by :func:`app.api.worker.write_results`: into ``<id>.partial/`` first, renamed
to ``<id>/`` once complete, so a job's folder is whole or absent. This module only locates, reads
and removes them, and never serves a path outside the data dir (names are checked, paths resolved).
"""

from __future__ import annotations

import io
import math
import re
import shutil
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from app.report.files import FIGURES_DIR
from app.report.writer import labelled, read_timeseries

FIGURE_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
JOB_ID = re.compile(r"^[0-9a-f]{32}$")
PARTIAL = ".partial"  # suffix of a job folder still being written


class ResultStore:
    """The job result folders under ``root``."""

    def __init__(self, root: Path) -> None:
        self.root = root
        root.mkdir(parents=True, exist_ok=True)
        self._real_root = root.resolve()
        self.remove_partials()

    def remove_partials(self) -> None:
        """Remove the folders of results being written (left by a server or worker killed while writing)."""
        for partial in self.root.glob(f"*{PARTIAL}"):
            shutil.rmtree(partial, ignore_errors=True)

    def _inside(self, path: Path) -> Path | None:
        """``path`` if it is a regular file that resolves (symlinks followed) to inside the data dir."""
        real = path.resolve()
        return path if real.is_relative_to(self._real_root) and real.is_file() else None

    def job_dir(self, job_id: str) -> Path:
        if not JOB_ID.match(job_id):
            raise ValueError(f"not a job id: {job_id!r}")
        return self.root / job_id

    def remove(self, job_id: str) -> None:
        shutil.rmtree(self.job_dir(job_id), ignore_errors=True)

    def figure(self, job_id: str, name: str) -> Path | None:
        """The PNG ``name`` of a job, or None when there is none (or the name is not a plain name)."""
        if not FIGURE_NAME.match(name):
            return None
        return self._inside(self.job_dir(job_id) / FIGURES_DIR / f"{name}.png")

    def figure_names(self, job_id: str) -> list[str]:
        folder = self.job_dir(job_id) / FIGURES_DIR
        return sorted(p.stem for p in folder.glob("*.png")) if folder.is_dir() else []

    def timeseries(self, job_id: str, every: int = 1) -> pa.Table | None:
        """Every ``every``-th row of the job's time series (``phase`` as codes), or None when it has none."""
        path = self._inside(self.job_dir(job_id) / "timeseries.parquet")
        if path is None:
            return None
        table = read_timeseries(path)
        return table.take(pa.array(range(0, table.num_rows, every))) if every > 1 else table


def table_to_csv(table: pa.Table) -> bytes:
    """The table as timeseries.csv has it (``phase`` by name)."""
    buffer = io.BytesIO()
    pacsv.write_csv(labelled(table), buffer)
    return buffer.getvalue()


def table_to_parquet(table: pa.Table) -> bytes:
    """The table as timeseries.parquet has it (``phase`` a dictionary column of names)."""
    buffer = io.BytesIO()
    pq.write_table(labelled(table), buffer)
    return buffer.getvalue()


def table_to_columns(table: pa.Table) -> dict[str, list[Any]]:
    """Column name to values, NaN as None (JSON has no NaN)."""
    return {
        name: [None if isinstance(v, float) and math.isnan(v) else v for v in table.column(name).to_pylist()]
        for name in table.column_names
    }
