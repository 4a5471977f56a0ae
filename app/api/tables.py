"""Tables over finished jobs: controllers side by side (comparisons), sweep aggregates and a sweep as
a docking study (app.report.study).

A sweep is polled while it runs, and may hold a thousand jobs: an ended job's part in its table and
study never changes, so it is read from the database once (its measures and its stored
:class:`~app.messages.StudyPoint`, never its files) and kept in :class:`EndedJobs`; a GET then reads
only the states of the sweep's jobs and the rows of those that ended since the last one.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.api.db import JobRow, SweepRow
from app.api.schemas import (
    CrossingPublic,
    EnvelopePublic,
    GroupStatus,
    MetricsTable,
    StudyPublic,
    StudySummary,
    SweepPoint,
    SweepSummary,
    SweepTable,
    TableRow,
)
from app.messages import ACTIVE, ENDED, JobStatus, StudyPoint
from app.report.measures import measure_values, spread_of
from app.report.study import Trace, common_funnel_radius, envelope, judged, success, trace_of

ENDED_JOBS_KEPT = 5000  # ended sweep jobs whose part is kept in memory (about 5 kB each: 25 MB at most)
SWEEPS_KEPT = 64  # sweeps whose last aggregates are kept
READ_AT_ONCE = 500  # job rows read per query (SQLite's limit on the parameters of one statement is far above)
T = TypeVar("T")


def group_status(statuses: Iterable[str]) -> GroupStatus:
    statuses = list(statuses)
    if statuses and all(s == "queued" for s in statuses):
        return "queued"
    return "running" if any(s in ACTIVE for s in statuses) else "done"


def comparison_table(jobs: Sequence[JobRow], metrics: Sequence[str]) -> MetricsTable:
    """One row per measure, one column per controller (null where that job has no value)."""
    columns = [job.config["controller"] for job in jobs]
    values = [measure_values(job.metrics or {}, metrics) if job.status == "succeeded" else {} for job in jobs]
    rows = [TableRow(metric=m, values={c: v.get(m) for c, v in zip(columns, values)}) for m in metrics]
    return MetricsTable(columns=columns, rows=rows)


@dataclass(frozen=True)
class Contribution:
    """What an ended job adds to its sweep's table and study."""

    row: SweepPoint  # its row of the table (measures all None unless it succeeded)
    judged: bool  # it ended with measures (succeeded, or failed mid-run): in the study's counts and charts
    docked: bool | None  # its verdict (None: not judged, or no station)
    trace: Trace | None
    offset: tuple[float, float] | None  # where it crossed the entry plane: right, down (m)
    funnel_radius: float | None


def contribution(
    job_id: str,
    status: JobStatus,
    point: dict[str, float] | None,
    metrics: Mapping[str, Any] | None,
    study: StudyPoint | None,
    names: Sequence[str],
) -> Contribution:
    """An ended job's part, from its stored measures and study point (None for a job run before
    jobs stored one: it counts in the success rate, not in the charts)."""
    counts = judged(status, metrics)
    docked = metrics.get("docked") if counts and metrics is not None else None
    traced = study if counts else None
    values = measure_values(metrics or {}, names) if status == "succeeded" else dict.fromkeys(names)
    return Contribution(
        row=_row(job_id, status, point, values),
        judged=counts,
        docked=docked,
        trace=None if traced is None else trace_of(traced),
        offset=None if traced is None or traced["offset"] is None else (traced["offset"][0], traced["offset"][1]),
        funnel_radius=None if study is None else float(study["funnel_radius"]),
    )


def _row(job_id: str, status: JobStatus, point: dict[str, float] | None, values: dict[str, float | None]) -> SweepPoint:
    """A table row from values already checked, so not validated again (a thousand rows a poll)."""
    return SweepPoint.model_construct(job_id=job_id, status=status, values=point or {}, metrics=values)


class EndedJobs:
    """The :class:`Contribution` of ended sweep jobs by job id, at most ``size`` of them (the least
    recently read go first), and the last aggregate of each sweep over the ended jobs it was made
    of; safe to share between the server's threads."""

    def __init__(self, size: int = ENDED_JOBS_KEPT, sweeps: int = SWEEPS_KEPT) -> None:
        self.size, self.sweeps = size, sweeps
        self._kept: OrderedDict[str, Contribution] = OrderedDict()
        self._aggregates: OrderedDict[tuple[str, str], tuple[tuple[str, ...], Any]] = OrderedDict()
        self._lock = threading.Lock()

    def get_many(self, ids: Iterable[str]) -> dict[str, Contribution]:
        with self._lock:
            found = {i: self._kept[i] for i in ids if i in self._kept}
            for i in found:
                self._kept.move_to_end(i)
        return found

    def put_many(self, parts: Mapping[str, Contribution]) -> None:
        with self._lock:
            self._kept.update(parts)
            while len(self._kept) > self.size:
                self._kept.popitem(last=False)

    def aggregate(self, sweep_id: str, kind: str, ended: tuple[str, ...], make: Callable[[], T]) -> T:
        """``make()``, or what it gave when last asked for ``kind`` of this sweep over the same ended jobs."""
        with self._lock:
            last = self._aggregates.get((sweep_id, kind))
        if last is not None and last[0] == ended:
            return cast(T, last[1])
        value = make()
        with self._lock:
            self._aggregates[(sweep_id, kind)] = (ended, value)
            self._aggregates.move_to_end((sweep_id, kind))
            while len(self._aggregates) > self.sweeps:
                self._aggregates.popitem(last=False)
        return value


@dataclass(frozen=True)
class SweepJob:
    """One job of a sweep as its table and study see it (``ended`` None while it runs)."""

    id: str
    status: JobStatus
    point: dict[str, float]
    ended: Contribution | None


def sweep_jobs(session: Session, sweep: SweepRow, cache: EndedJobs) -> list[SweepJob]:
    """The sweep's jobs in their order, the ended ones with their contribution: from ``cache``, or
    read now (measures and study point only) for those that ended since it was last asked."""
    listed = session.execute(
        select(JobRow.id, JobRow.status, JobRow.point).where(JobRow.sweep_id == sweep.id).order_by(JobRow.position)
    ).all()
    ended = [job.id for job in listed if job.status in ENDED]
    known = cache.get_many(ended)
    missing = [job_id for job_id in ended if job_id not in known]
    read: dict[str, Contribution] = {}
    for start in range(0, len(missing), READ_AT_ONCE):
        chunk = missing[start : start + READ_AT_ONCE]
        query = select(JobRow.id, JobRow.status, JobRow.point, JobRow.metrics, JobRow.study).where(JobRow.id.in_(chunk))
        for job in session.execute(query):
            read[job.id] = contribution(job.id, job.status, job.point, job.metrics, job.study, sweep.metrics)
    cache.put_many(read)
    known.update(read)
    return [SweepJob(job.id, job.status, job.point or {}, known.get(job.id)) for job in listed]


def ended_ids(jobs: Sequence[SweepJob]) -> tuple[str, ...]:
    """What a sweep's aggregates are made of: its ended jobs (they change no more)."""
    return tuple(job.id for job in jobs if job.ended is not None)


def sweep_table(
    jobs: Sequence[SweepJob], fields: Sequence[str], metrics: Sequence[str], summary: dict[str, SweepSummary]
) -> SweepTable:
    """One row per sweep point, with ``summary`` (:func:`sweep_summary`)."""
    empty = dict.fromkeys(metrics)
    rows = [job.ended.row if job.ended else _row(job.id, job.status, job.point, empty) for job in jobs]
    return SweepTable(fields=list(fields), metrics=list(metrics), rows=rows, summary=summary)


def sweep_summary(jobs: Sequence[SweepJob], metrics: Sequence[str]) -> dict[str, SweepSummary]:
    """Count, mean, std, min and max of each measure over the succeeded jobs."""
    succeeded = [job.ended.row.metrics for job in jobs if job.ended is not None and job.status == "succeeded"]
    return {m: SweepSummary(**asdict(spread_of(values[m] for values in succeeded))) for m in metrics}


def study_summary(jobs: Sequence[SweepJob]) -> StudySummary | None:
    """The success rate over the judged runs with a verdict; None until one has a verdict."""
    ended = [job.ended for job in jobs if job.ended is not None]
    rate = success([part.docked for part in ended])
    if rate is None:
        return None
    return StudySummary(
        runs=rate.runs,
        docked=rate.docked,
        success_rate=rate.rate,
        wilson_low=rate.low,
        wilson_high=rate.high,
        without_verdict=len(ended) - rate.runs,
    )


def _listed(values: NDArray[np.float64]) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in values]


def study_public(sweep_id: str, jobs: Sequence[SweepJob]) -> StudyPublic:
    """The success rate, the error envelope over the judged runs and their entry-plane crossings."""
    judged = [(job.id, job.ended) for job in jobs if job.ended is not None and job.ended.judged]
    traced = [part.trace for _, part in judged if part.trace is not None]
    band = envelope(traced)
    radii = [part.funnel_radius for _, part in judged if part.funnel_radius is not None]
    return StudyPublic(
        sweep_id=sweep_id,
        summary=study_summary(jobs),
        funnel_radius=common_funnel_radius(radii),
        envelope=None
        if band is None
        else EnvelopePublic(
            t=band.t.tolist(),
            p5=_listed(band.p5),
            p50=_listed(band.p50),
            p95=_listed(band.p95),
            runs=band.runs.tolist(),
        ),
        crossings=[
            CrossingPublic(job_id=job_id, right_m=part.offset[0], down_m=part.offset[1], docked=part.docked)
            for job_id, part in judged
            if part.offset is not None and part.docked is not None
        ],
        never_crossed=sum(part.docked is not None and part.offset is None for _, part in judged),
        untraced=len(judged) - len(traced),
    )
