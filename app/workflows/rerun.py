"""Repeating one row of a study (``uuv rerun FOLDER ROW``): the study's request is the command its
study.md records, the row's values are its line of study.csv; the row is run again in this process
and its config digest, verdict and measures are set beside the published ones."""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

from app.config.loader import ConfigError, config_digest
from app.config.points import field_kinds
from app.prepare import prepare
from app.report.writer import result_summary, write_run
from app.simulate import RunResult, simulate
from app.workflows.study import MADE_BY, PERTURBATION, Study, measure_cells, point_config

_MADE_BY = re.compile("^" + re.escape(MADE_BY).replace(re.escape("{}"), "(?P<command>.+)") + "$", re.MULTILINE)
KEY_MEASURES = ("docked", "dock_miss_m", "dock_heading_error_rad", "dock_pitch_error_rad", "final_error_m")


def clocked(measure: str) -> bool:
    """Whether a measure is a time taken by the computer (it differs between any two runs)."""
    return measure.startswith(("wall_time", "solve_time"))


def recorded_command(folder: Path) -> str:
    """The command that made the study in ``folder``, as its study.md records it; :class:`ConfigError` otherwise."""
    path = folder / "study.md"
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([(str(path), f"cannot read: {exc.strerror}")]) from None
    match = _MADE_BY.search(text)
    if match is None:
        raise ConfigError([(str(path), "records no command (no line 'Made by `uuv study ...`.')")])
    return match["command"]


def published_row(folder: Path, row: int) -> dict[str, str]:
    """Row ``row`` of the study's study.csv (the ``run`` column), by column; :class:`ConfigError` otherwise."""
    path = folder / "study.csv"
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ConfigError([(str(path), f"cannot read: {exc.strerror}")]) from None
    for line in rows:
        if line.get("run") == str(row):
            return line
    raise ConfigError([("ROW", f"{path} has no run {row}; its runs are 0 to {len(rows) - 1}")])


@dataclass(frozen=True)
class RowCheck:
    """A study's row and its repetition: the published line of study.csv, the rerun's config digest
    and its cells in study.csv's format (``status``, ``dock_reason`` and the headline measures)."""

    row: int
    published: dict[str, str]
    digest: str
    cells: dict[str, str]
    result: RunResult

    @property
    def same_config(self) -> bool:
        return self.published.get("config_digest") == self.digest

    @property
    def differing(self) -> list[str]:
        """The cells that differ from the published ones (the computer's timings aside)."""
        return [k for k, v in self.cells.items() if not clocked(k) and self.published.get(k) != v]

    @property
    def sensitive(self) -> bool:
        """Whether the study marked the row's verdict as sensitive to a perturbation of its start."""
        return self.published.get("sensitive") == "1"


def rerun_row(study: Study, folder: Path, row: int, out: Path | None = None) -> RowCheck:
    """Run row ``row`` of the study in ``folder`` again (``study`` is its recorded request), its
    files into ``out`` if given."""
    published = published_row(folder, row)
    fields = [r.field for r in study.ranges]
    integer = field_kinds(study.base, fields)
    missing = [f for f in fields if f not in published]
    if missing:
        raise ConfigError([(str(folder / "study.csv"), f"has no column for the varied {missing}")])
    try:
        point = {f: int(published[f]) if integer[f] else float(published[f]) for f in fields}
    except ValueError as exc:
        raise ConfigError([(str(folder / "study.csv"), f"run {row}: {exc}")]) from None
    cfg = point_config(study.base, point, integer)
    prepare(cfg)
    result = simulate(cfg)
    if out is not None:
        write_run(result, out, figures=False)
    metrics = result_summary(result)
    cells = {"status": result.status, "dock_reason": metrics.get("dock_reason") or ""}
    cells.update(measure_cells(result.status, metrics))
    return RowCheck(row, published, config_digest(cfg), cells, result)


def check_lines(check: RowCheck) -> list[str]:
    """What ``uuv rerun`` prints: the verdict and key measures beside the published ones, the
    digests, and whether all is identical."""
    names = ["status", *KEY_MEASURES]
    width = max(map(len, names))
    lines = [f"{'':{width}}  {'published':>24}  {'rerun':>24}"]
    lines += [f"{n:{width}}  {check.published.get(n, ''):>24}  {check.cells[n]:>24}" for n in names]
    lines += [
        f"why it did not dock: published {check.published.get('dock_reason') or '-'}",
        f"                     rerun     {check.cells['dock_reason'] or '-'}",
        f"config digest: published {check.published.get('config_digest') or '(none published)'}",
        f"               rerun     {check.digest}",
        f"config: {'identical' if check.same_config else 'DIFFERENT'}",
    ]
    differing = check.differing
    compared = sum(not clocked(k) for k in check.cells)
    if differing:
        lines.append(f"outcome: {len(differing)} of {compared} cells differ: {', '.join(differing)}")
    else:
        lines.append(f"outcome: identical ({compared} cells: status, verdict, measures; timings aside)")
    if check.sensitive:
        lines.append(f"the study marked this row sensitive: its verdict flips when its start moves {PERTURBATION}")
    return lines
