"""Tables over finished jobs: controllers side by side (comparisons) and sweep aggregates."""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from app.api.db import JobRow
from app.api.schemas import GroupStatus, MetricsTable, SweepPoint, SweepSummary, SweepTable, TableRow
from app.config.loader import flatten
from app.messages import ACTIVE

HEADLINE_METRICS = (
    "docked",
    "dock_miss_m",
    "dock_heading_error_rad",
    "dock_pitch_error_rad",
    "dock_speed_mps",
    "settling_time_s",
    "rms_error_after_settling_m",
    "max_error_after_settling_m",
    "final_error_m",
    "iterations.H.mean",
    "iterations.S.mean",
    "solve_time_ms.H.mean",
    "solve_time_ms.S.mean",
    "phases.docking.max_roll_excess_rad",
    "phases.docking.max_pitch_excess_rad",
    "transition_duration_s",
    "infeasible_events",
    "control_effort_Ns",
    "chattering_N",
    *(f"smoothness.{name}" for name in ("high_band_rms_N", "variation_by_phase_N.search[0]", "variation_N[0]")),
    "wall_time_s",
)


def flatten_metrics(metrics: Mapping[str, Any]) -> dict[str, float | None]:
    """Numeric leaves of a metrics tree by dotted name (list entries as ``name[i]``; NaN as None; a
    verdict as 1 or 0, so that its mean over a sweep is a success rate)."""
    return {
        name: None if value is None or not math.isfinite(value) else float(value)
        for name, value in flatten(metrics, lists=True).items()
        if value is None or isinstance(value, (int, float))
    }


def group_status(statuses: Iterable[str]) -> GroupStatus:
    statuses = list(statuses)
    if statuses and all(s == "queued" for s in statuses):
        return "queued"
    return "running" if any(s in ACTIVE for s in statuses) else "done"


def comparison_table(jobs: Sequence[JobRow], metrics: Sequence[str]) -> MetricsTable:
    """One row per measure, one column per controller (null where that job has no value)."""
    columns = [job.config["controller"] for job in jobs]
    flat = [flatten_metrics(job.metrics) if job.status == "succeeded" and job.metrics else {} for job in jobs]
    rows = [TableRow(metric=m, values={c: f.get(m) for c, f in zip(columns, flat)}) for m in metrics]
    return MetricsTable(columns=columns, rows=rows)


def sweep_table(jobs: Sequence[JobRow], fields: Sequence[str], metrics: Sequence[str]) -> SweepTable:
    """One row per sweep point, and mean/std/min/max of each measure over the succeeded points."""
    rows = []
    for job in jobs:
        flat = flatten_metrics(job.metrics) if job.status == "succeeded" and job.metrics else {}
        rows.append(
            SweepPoint(
                job_id=job.id,
                status=job.status,
                values=job.point or {},
                metrics={m: flat.get(m) for m in metrics},
            )
        )
    summary = {}
    for m in metrics:
        values = [v for r in rows if r.status == "succeeded" and (v := r.metrics[m]) is not None]
        summary[m] = SweepSummary(
            count=len(values),
            mean=statistics.fmean(values) if values else None,
            std=statistics.pstdev(values) if values else None,
            min=min(values, default=None),
            max=max(values, default=None),
        )
    return SweepTable(fields=list(fields), metrics=list(metrics), rows=rows, summary=summary)
