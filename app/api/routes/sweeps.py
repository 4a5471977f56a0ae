"""Sweeps: a grid or a seeded Monte Carlo over numeric config fields, the aggregated measures, and a sweep as a
docking study (its success rate, error envelope and entry-plane crossings)."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from app.api.db import SweepRow, utcnow
from app.api.deps import ClientDep, EndedJobsDep, ManagerDep, SessionDep, SettingsDep
from app.api.lookup import find
from app.api.manager import NewJob
from app.api.scenarios import resolve, with_overrides
from app.api.schemas import GroupStatus, StudyPublic, SweepCreate, SweepListItem, SweepPublic, SweepsPublic, errors
from app.api.sweeps import check_fields, sweep_points
from app.api.tables import (
    EndedJobs,
    SweepJob,
    ended_ids,
    group_status,
    study_public,
    study_summary,
    sweep_jobs,
    sweep_summary,
    sweep_table,
)
from app.api.views import group_page
from app.config.points import point_overrides
from app.messages import ENDED
from app.report.measures import HEADLINE_METRICS

router = APIRouter(prefix="/sweeps", tags=["sweeps"])


def public(row: SweepRow, jobs: list[SweepJob], cache: EndedJobs, rows: bool = True) -> SweepPublic:
    """The sweep with its table; the aggregates over its ended jobs made once per set of them."""
    statuses = [job.status for job in jobs]
    ended = ended_ids(jobs)
    return SweepPublic(
        id=row.id,
        created_at=row.created_at,
        status=group_status(statuses),
        mode=row.request["mode"],
        fields=row.fields,
        count=len(jobs),
        done=sum(s in ENDED for s in statuses),
        study=cache.aggregate(row.id, "success", ended, lambda: study_summary(jobs)),
        table=sweep_table(
            jobs if rows else [],
            row.fields,
            row.metrics,
            cache.aggregate(row.id, "summary", ended, lambda: sweep_summary(jobs, row.metrics)),
        ),
    )


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=SweepPublic, responses=errors(429))
async def create_sweep(
    body: SweepCreate,
    manager: ManagerDep,
    settings: SettingsDep,
    client: ClientDep,
    response: Response,
    cache: EndedJobsDep,
) -> SweepPublic:
    """Every point is validated before any job is queued; a point outside a bound is a 422."""
    base = resolve(body, body.controller)
    integer = check_fields(body, base)
    points = sweep_points(body, integer, settings.max_sweep_jobs)
    request = body.model_dump(mode="json")
    jobs = [
        NewJob(with_overrides(base, point_overrides(base, point, integer), ("points", i)), request, body.figures, point)
        for i, point in enumerate(points)
    ]
    row = SweepRow(
        id=uuid.uuid4().hex,
        created_at=utcnow(),
        request=request,
        fields=[p.field for p in body.parameters],
        metrics=body.metrics or list(HEADLINE_METRICS),
    )
    rows = manager.create(jobs, group=row, client=client)
    response.headers["Location"] = f"/api/sweeps/{row.id}"
    return public(row, [SweepJob(job.id, job.status, job.point or {}, None) for job in rows], cache)


@router.get("", response_model=SweepsPublic)
def list_sweeps(
    session: SessionDep,
    status_: Annotated[GroupStatus | None, Query(alias="status", description="Only sweeps in this state")] = None,
    scenario: Annotated[str | None, Query(description="Only sweeps of this scenario (its name)")] = None,
    offset: Annotated[int, Query(ge=0, le=2**62, description="Sweeps to skip (newest first)")] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> SweepsPublic:
    """Sweeps, newest first, a page at a time."""
    page, count = group_page(session, SweepRow, status_, scenario, offset, limit)
    data = [SweepListItem(**group.summary(row), mode=row.request["mode"], fields=row.fields) for row, group in page]
    return SweepsPublic(data=data, count=count)


@router.get("/{sweep_id}", response_model=SweepPublic, responses=errors(404))
def read_sweep(
    sweep_id: str,
    session: SessionDep,
    cache: EndedJobsDep,
    rows: Annotated[
        bool, Query(description="false: the summary and the success rate without a row per job (polling a big sweep)")
    ] = True,
) -> SweepPublic:
    """The sweep, its docking success rate and its table so far; the id may be its first 8 characters or more."""
    row = find(session, SweepRow, sweep_id, "sweep")
    return public(row, sweep_jobs(session, row, cache), cache, rows)


@router.get("/{sweep_id}/study", response_model=StudyPublic, responses=errors(404))
def read_study(sweep_id: str, session: SessionDep, cache: EndedJobsDep) -> StudyPublic:
    """The sweep as a docking study so far: the success rate with its 95 % Wilson interval, the p5/p50/p95
    envelope of the position error over time, and where each run crossed the station's entry plane."""
    row = find(session, SweepRow, sweep_id, "sweep")
    jobs = sweep_jobs(session, row, cache)
    return cache.aggregate(row.id, "study", ended_ids(jobs), lambda: study_public(row.id, jobs))
