"""Writing a run's results to a folder: config, metrics, events, time series and figures.

Every file is written to a temporary name and renamed into place, so a reader never sees a
half-written result. The ``phase`` column is named in the files (``search``, ``transition``,
``docking``: text in the CSV, a dictionary column in the Parquet); :func:`read_timeseries` gives it
back as the codes of :class:`~app.sim.phases.Phase`, from new files and from those written before.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from app.config.loader import config_to_dict
from app.report.files import FIGURES_DIR, STATE_NAMES, atomic_write
from app.sim.navigation import latest_fix_times
from app.sim.phases import Phase
from app.sim.runner import RunLog
from app.simulate import RunResult

PHASE_NAMES = tuple(phase.name.lower() for phase in Phase)  # the phase column's labels, by code
RENAMED = {f"nu_r_{i}": f"nu_cmd_{i}" for i in range(1, 7)}  # columns of runs written before, by their names now


def timeseries_columns(log: RunLog) -> dict[str, NDArray[Any]]:
    """The columns of ``timeseries.csv`` in order: one row per sample, SI units and radians."""
    n = log.n
    cols: dict[str, NDArray[Any]] = {"t": log.t[:n]}
    cols.update({name: log.x[:n, i] for i, name in enumerate(STATE_NAMES)})
    cols.update({name: log.p_d[:n, i] for i, name in enumerate(("x_d", "y_d", "z_d"))})
    for prefix, arr in (
        ("tau", log.tau),
        ("tau_cmd", log.tau_cmd),
        ("tau_d", log.tau_d),
        ("tau_d_hat", log.tau_d_hat),
        ("nu_cmd", log.nu_cmd),
    ):
        cols.update({f"{prefix}_{i + 1}": arr[:n, i] for i in range(6)})
    cols["theta_path"], cols["psi_path"] = log.path_attitude[:n, 0], log.path_attitude[:n, 1]
    cols["w_H"] = log.scalars["w_H"][:n]
    cols["station_distance"] = log.scalars["station_distance"][:n]  # navigated, as the range trigger reads it
    cols["phase"] = log.phase[:n].astype(np.int64)
    for name in ("iter_H", "iter_S", "solve_ms_H", "solve_ms_S", "step_ms"):
        cols[name] = log.scalars[name][:n]
    cols.update({f"eta_hat_{i + 1}": log.eta_hat[:n, i] for i in range(6)})  # the pose the controller saw
    cols.update({f"tau_c_{i + 1}": log.tau_c[:n, i] for i in range(6)})  # the current's effect (NaN: still water)
    cols["usbl_fix_t"] = latest_fix_times(log.t[:n], log.scalars["usbl_fix"][:n])  # the latest USBL fix (s)
    cols.update({f"v_c_hat_{i + 1}": log.v_c_hat[:n, i] for i in range(3)})  # the current the controller saw
    cols.update({f"nav_sigma_{i + 1}": log.nav_sigma[:n, i] for i in range(3)})  # the position estimate's 1-sigma
    for i, name in enumerate(log.actuators):  # vehicle.actuation's: command and state (rev/s, rad, N)
        cols[f"act_cmd_{name}"], cols[f"act_{name}"] = log.act_cmd[:n, i], log.act[:n, i]
    return cols


def write_json(path: Path, data: Any) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2, allow_nan=False, default=_json_default)))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_csv(path: Path, columns: dict[str, NDArray[Any]]) -> None:
    """One line per row, each number as ``%.10g`` (10 significant digits; ``nan``, ``inf``) and the phase
    by name, under a header of the column names: formatted row by row with one format string, which
    is several times faster than ``numpy.savetxt`` and writes the same bytes as it did."""
    names = list(columns)
    line = ",".join("%s" if name == "phase" else "%.10g" for name in names) + "\n"
    values = [
        np.asarray(PHASE_NAMES)[np.asarray(columns[name], dtype=np.int64)].tolist()
        if name == "phase"
        else np.asarray(columns[name], dtype=float).tolist()
        for name in names
    ]
    text = ",".join(names) + "\n" + "".join(line % row for row in zip(*values, strict=True))
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="ascii"))


def write_parquet(path: Path, columns: dict[str, NDArray[Any]]) -> None:
    table = labelled(pa.table({name: pa.array(values) for name, values in columns.items()}))
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def labelled(table: pa.Table) -> pa.Table:
    """``table`` with its ``phase`` codes as a dictionary column of :data:`PHASE_NAMES` (as stored)."""
    if "phase" not in table.column_names or pa.types.is_dictionary(table.schema.field("phase").type):
        return table
    codes = table.column("phase").combine_chunks().cast(pa.int8())
    column = pa.DictionaryArray.from_arrays(codes, pa.array(PHASE_NAMES))
    return table.set_column(table.schema.get_field_index("phase"), "phase", column)


def read_timeseries(source: Path | BinaryIO) -> pa.Table:
    """A ``timeseries.parquet`` (a file, or its bytes as served) with ``phase`` as integer codes
    (stored as a dictionary column of names, or as the codes themselves by runs written before) and
    the commanded velocity as ``nu_cmd_*`` (``nu_r_*`` in runs written before)."""
    table = pq.read_table(source)
    table = table.rename_columns([RENAMED.get(name, name) for name in table.column_names])
    if "phase" not in table.column_names or not pa.types.is_dictionary(table.schema.field("phase").type):
        return table
    phase = table.column("phase").combine_chunks()
    names = phase.dictionary.to_pylist()
    lookup = pa.array([PHASE_NAMES.index(name) for name in names], pa.int64())
    codes = lookup.take(phase.indices)
    return table.set_column(table.schema.get_field_index("phase"), "phase", codes)


def result_summary(result: RunResult) -> dict[str, Any]:
    """metrics.json: the measures plus the run's status and provenance."""
    return {
        "scenario": result.config.name,
        "controller": result.config.controller,
        "solver": result.config.solver.name,
        "status": result.status,
        "reason": result.reason,
        "version": result.version,
        **_finite(result.metrics),
    }


def _finite(data: Any) -> Any:
    """JSON has no NaN: non-finite numbers become null."""
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    if isinstance(data, float) and not np.isfinite(data):
        return None
    return data


def write_run(result: RunResult, out_dir: Path, figures: bool = True, csv: bool = True) -> list[Path]:
    """Write everything ``uuv run`` promises into ``out_dir``; returns the files written. Without
    ``csv`` the time series is stored once, as Parquet (the service derives its CSV downloads from
    it: formatting the CSV is a fifth of a case2 job's cost)."""
    out_dir = Path(out_dir)
    columns = timeseries_columns(result.log)
    files: dict[str, Callable[[Path], None]] = {
        "config.json": lambda p: write_json(p, {"version": result.version, "config": config_to_dict(result.config)}),
        "metrics.json": lambda p: write_json(p, result_summary(result)),
        "events.json": lambda p: write_json(p, [asdict(e) for e in result.events]),
    }
    if csv:
        files["timeseries.csv"] = lambda p: write_csv(p, columns)
    files["timeseries.parquet"] = lambda p: write_parquet(p, columns)
    written = []
    for name, write in files.items():
        write(out_dir / name)
        written.append(out_dir / name)
    if figures:
        from app.report.figures import write_figures  # matplotlib only when figures are wanted

        written += write_figures(result, out_dir / FIGURES_DIR)
    return written
