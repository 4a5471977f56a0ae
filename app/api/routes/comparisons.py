"""Comparisons: one scenario, several controllers, and their measures side by side."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query, Response, status
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.api.db import ComparisonRow, JobRow, utcnow
from app.api.deps import ClientDep, ManagerDep, SessionDep, StoreDep
from app.api.lookup import find
from app.api.manager import JobManager, NewJob
from app.api.paper import paper_comparison
from app.api.scenarios import resolve
from app.api.schemas import (
    ComparisonCreate,
    ComparisonPublic,
    ComparisonsPublic,
    ComparisonSummary,
    GroupStatus,
    errors,
)
from app.api.storage import ResultStore
from app.api.tables import comparison_table, group_status
from app.api.views import group_page, job_publics
from app.report.measures import HEADLINE_METRICS

router = APIRouter(prefix="/comparisons", tags=["comparisons"])


def public(
    session: Session, row: ComparisonRow, jobs: list[JobRow], manager: JobManager, store: ResultStore | None = None
) -> ComparisonPublic:
    """The comparison; once done, its table, and (given the store) ours beside the paper's numbers."""
    state = group_status(job.status for job in jobs)
    return ComparisonPublic(
        id=row.id,
        created_at=row.created_at,
        status=state,
        controllers=row.controllers,
        jobs=job_publics(session, jobs, manager),
        table=comparison_table(jobs, row.metrics) if state == "done" else None,
        paper=paper_comparison(jobs, store) if state == "done" and store is not None else None,
    )


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=ComparisonPublic, responses=errors(429))
async def create_comparison(
    body: ComparisonCreate, session: SessionDep, manager: ManagerDep, client: ClientDep, response: Response
) -> ComparisonPublic:
    """One job per controller on the same scenario (same preset or config, same overrides)."""
    request = body.model_dump(mode="json")
    jobs = [
        NewJob(resolve(body, controller, ("controllers", i)), request, body.figures)
        for i, controller in enumerate(body.controllers)
    ]
    row = ComparisonRow(
        id=uuid.uuid4().hex,
        created_at=utcnow(),
        request=request,
        controllers=body.controllers,
        metrics=body.metrics or list(HEADLINE_METRICS),
    )
    rows = manager.create(jobs, group=row, client=client)
    response.headers["Location"] = f"/api/comparisons/{row.id}"
    return public(session, row, rows, manager)


@router.get("", response_model=ComparisonsPublic)
def list_comparisons(
    session: SessionDep,
    status_: Annotated[GroupStatus | None, Query(alias="status", description="Only comparisons in this state")] = None,
    scenario: Annotated[str | None, Query(description="Only comparisons of this scenario (its name)")] = None,
    offset: Annotated[int, Query(ge=0, le=2**62, description="Comparisons to skip (newest first)")] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> ComparisonsPublic:
    """Comparisons, newest first, a page at a time."""
    page, count = group_page(session, ComparisonRow, status_, scenario, offset, limit)
    data = [ComparisonSummary(**group.summary(row), controllers=row.controllers) for row, group in page]
    return ComparisonsPublic(data=data, count=count)


@router.get("/{comparison_id}", response_model=ComparisonPublic, responses=errors(404))
def read_comparison(comparison_id: str, session: SessionDep, manager: ManagerDep, store: StoreDep) -> ComparisonPublic:
    """Plain ``def`` (run in a worker thread): a finished one reads its jobs' time series. The id may be
    its first 8 characters or more."""
    row = find(session, ComparisonRow, comparison_id, "comparison")
    jobs = list(session.scalars(select(JobRow).where(JobRow.comparison_id == row.id).order_by(JobRow.position)))
    return public(session, row, jobs, manager, store)
