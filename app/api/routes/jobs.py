"""Jobs: submit, list, read, cancel, re-run, delete, and the result files of one job."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response, status
from fastapi.responses import FileResponse
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.api.db import JobRow
from app.api.deps import ClientDep, JobDep, ManagerDep, SessionDep, StoreDep
from app.api.errors import not_found
from app.api.manager import JobManager, NewJob
from app.api.scenarios import resolve
from app.api.schemas import (
    EventsPublic,
    FiguresPublic,
    JobCreate,
    JobPublic,
    JobsPublic,
    JobStatus,
    MetricsPublic,
    TimeseriesPublic,
    errors,
)
from app.api.storage import table_to_columns, table_to_csv, table_to_parquet
from app.api.views import job_publics
from app.config.loader import validate
from app.config.schema import RunConfig
from app.messages import Event

router = APIRouter(prefix="/jobs", tags=["jobs"])
MAX_OFFSET = 2**62  # SQLite holds 64-bit integers: a larger offset is a 422, not a database overflow


def public(session: Session, row: JobRow, manager: JobManager) -> JobPublic:
    (job,) = job_publics(session, [row], manager)
    return job


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic, responses=errors(429))
async def create_job(
    body: JobCreate, session: SessionDep, manager: ManagerDep, client: ClientDep, response: Response
) -> JobPublic:
    """Queue one run; the answer's ``id`` names the job everywhere after."""
    cfg = resolve(body, body.controller)
    (row,) = manager.create([NewJob(cfg, body.model_dump(mode="json"), body.figures)], client=client)
    response.headers["Location"] = f"/api/jobs/{row.id}"
    return public(session, row, manager)


@router.get("", response_model=JobsPublic)
def list_jobs(
    session: SessionDep,
    manager: ManagerDep,
    status_: Annotated[JobStatus | None, Query(alias="status", description="Only jobs in this state")] = None,
    standalone: Annotated[bool, Query(description="Only jobs outside any comparison or sweep")] = False,
    offset: Annotated[int, Query(ge=0, le=MAX_OFFSET, description="Jobs to skip (newest first)")] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> JobsPublic:
    """Jobs, newest first, a page at a time."""
    query = select(JobRow)
    if status_ is not None:
        query = query.where(JobRow.status == status_)
    if standalone:
        query = query.where(JobRow.comparison_id.is_(None), JobRow.sweep_id.is_(None))
    count = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(query.order_by(JobRow.created_at.desc(), JobRow.id).offset(offset).limit(limit))
    return JobsPublic(data=job_publics(session, list(rows), manager), count=count)


@router.get("/{job_id}", response_model=JobPublic, responses=errors(404))
def read_job(job: JobDep, session: SessionDep, manager: ManagerDep) -> JobPublic:
    return public(session, job, manager)


@router.post(
    "/{job_id}/cancel", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic, responses=errors(404, 409)
)
async def cancel_job(job: JobDep, session: SessionDep, manager: ManagerDep) -> JobPublic:
    """A queued job is cancelled at once; a running one stops within a few samples."""
    return public(session, manager.cancel(job.id), manager)


@router.post(
    "/{job_id}/rerun", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic, responses=errors(404, 409, 429)
)
async def rerun_job(job: JobDep, session: SessionDep, manager: ManagerDep, client: ClientDep) -> JobPublic:
    """Run an ended job (interrupted, failed, cancelled or succeeded) again as a new job: the same config,
    edit schedule and options, ``rerun_of`` naming the original, which stays as it was."""
    return public(session, manager.rerun(job.id, client), manager)


@router.delete("/{job_id}", status_code=status.HTTP_204_NO_CONTENT, response_class=Response, responses=errors(404, 409))
async def delete_job(job: JobDep, manager: ManagerDep) -> Response:
    """Remove an ended job and its files."""
    manager.delete(job.id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/{job_id}/config", response_model=RunConfig, responses=errors(404))
async def read_config(job: JobDep) -> RunConfig:
    """The full config the job runs with: as submitted, with its edit schedule (``edits``: those it was
    submitted with, and the live edits it applied, once it has ended). Running it again repeats the run."""
    return validate(job.config)


@router.get("/{job_id}/metrics", response_model=MetricsPublic, responses=errors(404))
async def read_metrics(job: JobDep) -> MetricsPublic:
    """The measures of an ended job (404 while it has none)."""
    if job.metrics is None:
        raise not_found(f"job {job.id} has no metrics ({job.status})")
    return MetricsPublic.model_validate(job.metrics)


@router.get("/{job_id}/events", response_model=EventsPublic, responses=errors(404))
def read_events(job: JobDep) -> EventsPublic:
    data = [Event(k=e.k, t=e.t, kind=e.kind, detail=e.detail) for e in job.events]
    return EventsPublic(data=data, count=len(data))


@router.get(
    "/{job_id}/timeseries",
    response_class=Response,
    responses={
        200: {
            "model": TimeseriesPublic,
            "content": {"application/json": {}, "text/csv": {}, "application/vnd.apache.parquet": {}},
        },
        **errors(404),
    },
)
async def read_timeseries(
    job: JobDep,
    store: StoreDep,
    format: Annotated[Literal["json", "csv", "parquet"], Query(description="Encoding of the table")] = "json",
    every: Annotated[int, Query(ge=1, le=100_000, description="Keep every N-th sample")] = 1,
) -> Response:
    """One row per sample (SI units, radians), the columns of timeseries.csv."""
    table = await asyncio.to_thread(store.timeseries, job.id, every)
    if table is None:
        raise not_found(f"job {job.id} has no time series ({job.status})")
    if format == "csv":
        return Response(table_to_csv(table), media_type="text/csv")
    if format == "parquet":
        return Response(table_to_parquet(table), media_type="application/vnd.apache.parquet")
    body = {"columns": table.column_names, "count": table.num_rows, "data": table_to_columns(table)}
    return Response(json.dumps(body, allow_nan=False), media_type="application/json")


@router.get("/{job_id}/figures", response_model=FiguresPublic, responses=errors(404))
def list_figures(job: JobDep, store: StoreDep) -> FiguresPublic:
    names = store.figure_names(job.id)
    return FiguresPublic(data=names, count=len(names))


@router.get(
    "/{job_id}/figures/{name}.png",
    response_class=FileResponse,
    responses={200: {"content": {"image/png": {}}}, **errors(404)},
)
def read_figure(job: JobDep, store: StoreDep, name: str) -> FileResponse:
    path = store.figure(job.id, name)
    if path is None:
        raise not_found(f"job {job.id} has no figure {name!r}")
    return FileResponse(path, media_type="image/png")
