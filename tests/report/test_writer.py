"""The phase column is named in the result files (text in the CSV, a dictionary column in the
Parquet) and read back as the codes of app.sim.phases.Phase, from files old and new; the CSV's bytes
are those numpy.savetxt wrote before."""

from __future__ import annotations

import csv
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from hypothesis import given
from hypothesis import strategies as st

from app.config.loader import load_config
from app.report.writer import PHASE_NAMES, labelled, read_timeseries, timeseries_columns, write_csv, write_parquet
from app.sim.phases import Phase
from app.simulate import simulate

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


def savetxt_csv(path, columns) -> None:
    """The writer this one replaced (numpy.savetxt of %.10g strings): the oracle for its bytes."""
    names = list(columns)
    text = {c: np.char.mod("%.10g", np.asarray(columns[c], dtype=float)) for c in names if c != "phase"}
    text["phase"] = np.asarray(PHASE_NAMES)[np.asarray(columns["phase"], dtype=np.int64)]
    rows = np.column_stack([text[c] for c in names])
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="", fmt="%s")


AWKWARD = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, 5e-324, 1e-5, 0.1, 1e16])


@given(st.lists(st.tuples(AWKWARD, AWKWARD, st.sampled_from(list(Phase))), max_size=30))
def test_the_csv_is_byte_for_byte_what_savetxt_wrote(rows):
    columns = {
        "t": np.array([r[0] for r in rows], dtype=float),
        "x": np.array([r[1] for r in rows], dtype=float),
        "phase": np.array([r[2] for r in rows], dtype=np.int64),
    }
    with tempfile.TemporaryDirectory() as folder:
        write_csv(Path(folder) / "new.csv", columns)
        savetxt_csv(Path(folder) / "old.csv", columns)
        new, old = (Path(folder) / "new.csv").read_bytes(), (Path(folder) / "old.csv").read_bytes()
    assert new == old, (new[:300], old[:300])


def test_the_csv_of_a_whole_run_reads_back_the_same_numbers_as_before(tmp_path):
    """Every column of a real case2 run, as the readers parse it: the same float64 values as savetxt's file."""
    columns = timeseries_columns(simulate(load_config("case2", {"duration": 0.3})).log)
    write_csv(tmp_path / "new.csv", columns)
    savetxt_csv(tmp_path / "old.csv", columns)
    with open(tmp_path / "new.csv") as new, open(tmp_path / "old.csv") as old:
        assert list(csv.reader(new)) == list(csv.reader(old))
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "old.csv").read_bytes()


def test_a_file_written_before_with_nu_r_reads_as_nu_cmd(tmp_path):
    """Runs written before the rename stored the commanded velocity as nu_r_*: it reads as nu_cmd_*."""
    path = tmp_path / "timeseries.parquet"
    pq.write_table(pa.table({"t": [0.0, 0.1], "nu_r_1": [1.0, 2.0], "phase": pa.array([0, 1], pa.int64())}), path)
    table = read_timeseries(path)
    assert table.column_names == ["t", "nu_cmd_1", "phase"]
    assert table.column("nu_cmd_1").to_pylist() == [1.0, 2.0]
