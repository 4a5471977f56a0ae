"""The phase column is named in the result files (text in the CSV, a dictionary column in the
Parquet) and read back as the codes of app.sim.phases.Phase, from files old and new."""

from __future__ import annotations

import csv

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from app.report.writer import PHASE_NAMES, labelled, read_timeseries, write_csv, write_parquet
from app.sim.phases import Phase

COLUMNS = {
    "t": np.array([0.0, 0.1, 0.2, 0.3]),
    "x": np.array([1.0, 1.5, np.nan, 2.0]),
    "phase": np.array([Phase.SEARCH, Phase.TRANSITION, Phase.DOCKING, Phase.DOCKING], dtype=np.int64),
}


def test_the_csv_names_the_phases(tmp_path):
    write_csv(tmp_path / "ts.csv", COLUMNS)
    with open(tmp_path / "ts.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "x", "phase"]
    assert [r[2] for r in rows[1:]] == ["search", "transition", "docking", "docking"], rows
    assert [r[1] for r in rows[1:]] == ["1", "1.5", "nan", "2"], "numbers as before (%.10g)"


def test_the_parquet_phase_is_a_dictionary_column_read_back_as_codes(tmp_path):
    write_parquet(tmp_path / "ts.parquet", COLUMNS)
    stored = pq.read_table(tmp_path / "ts.parquet").column("phase")
    assert pa.types.is_dictionary(stored.type), stored.type
    assert stored.to_pylist() == ["search", "transition", "docking", "docking"]
    back = read_timeseries(tmp_path / "ts.parquet")
    assert back.column("phase").to_pylist() == [0, 1, 2, 2]
    assert back.column("x").to_pylist()[:2] == [1.0, 1.5]


def test_a_file_written_before_with_integer_phases_still_reads(tmp_path):
    pq.write_table(pa.table({"t": [0.0, 0.1], "phase": pa.array([0, 2], pa.int64())}), tmp_path / "old.parquet")
    assert read_timeseries(tmp_path / "old.parquet").column("phase").to_pylist() == [0, 2]


def test_labelled_names_codes_once():
    table = labelled(pa.table({"phase": pa.array([2, 1, 0], pa.int64())}))
    assert table.column("phase").to_pylist() == ["docking", "transition", "search"]
    assert labelled(table).equals(table), "an already labelled table is left as it is"
    assert PHASE_NAMES == ("search", "transition", "docking")
