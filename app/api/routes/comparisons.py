"""Comparisons: one scenario, several controllers, and their measures side by side."""

from __future__ import annotations

import uuid

from fastapi import APIRouter, Response, status
from sqlalchemy import select

from app.api.db import ComparisonRow, JobRow, utcnow
from app.api.deps import ClientDep, ManagerDep, SessionDep, StoreDep
from app.api.errors import not_found
from app.api.manager import JobManager, NewJob
from app.api.paper import paper_comparison
from app.api.scenarios import resolve
from app.api.schemas import ComparisonCreate, ComparisonPublic, JobPublic, errors
from app.api.storage import ResultStore
from app.api.tables import HEADLINE_METRICS, comparison_table, group_status

router = APIRouter(prefix="/comparisons", tags=["comparisons"])


def public(
    row: ComparisonRow, jobs: list[JobRow], manager: JobManager, store: ResultStore | None = None
) -> ComparisonPublic:
    """The comparison; once done, its table, and (given the store) ours beside the paper's numbers."""
    state = group_status(job.status for job in jobs)
    return ComparisonPublic(
        id=row.id,
        created_at=row.created_at,
        status=state,
        controllers=row.controllers,
        jobs=[JobPublic.from_row(job, manager.live_progress(job.id), manager.compiling.get(job.id)) for job in jobs],
        table=comparison_table(jobs, row.metrics) if state == "done" else None,
        paper=paper_comparison(jobs, store) if state == "done" and store is not None else None,
    )


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=ComparisonPublic, responses=errors(429))
async def create_comparison(
    body: ComparisonCreate, manager: ManagerDep, client: ClientDep, response: Response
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
    return public(row, rows, manager)


@router.get("/{comparison_id}", response_model=ComparisonPublic, responses=errors(404))
def read_comparison(comparison_id: str, session: SessionDep, manager: ManagerDep, store: StoreDep) -> ComparisonPublic:
    """Plain ``def`` (run in a worker thread): a finished one reads its jobs' time series."""
    row = session.get(ComparisonRow, comparison_id)
    if row is None:
        raise not_found(f"no comparison {comparison_id!r}")
    jobs = list(session.scalars(select(JobRow).where(JobRow.comparison_id == row.id).order_by(JobRow.position)))
    return public(row, jobs, manager, store)
