"""Dependencies of the routes: the objects the app's lifespan built, as ``Annotated`` aliases."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from sqlalchemy.orm import Session

from app.api.db import Database, JobRow
from app.api.lookup import find
from app.api.manager import JobManager
from app.api.settings import Settings
from app.api.storage import ResultStore
from app.api.tables import EndedJobs


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_manager(request: Request) -> JobManager:
    return request.app.state.manager


def get_store(request: Request) -> ResultStore:
    return request.app.state.store


def get_ended_jobs(request: Request) -> EndedJobs:
    return request.app.state.ended_jobs


def get_session(request: Request) -> Iterator[Session]:
    db: Database = request.app.state.db
    with db.session() as session:
        yield session


def get_client(request: Request) -> str:
    """Who is asking, for the per-client job limit: the peer's IP address."""
    return request.client.host if request.client is not None else "unknown"


SettingsDep = Annotated[Settings, Depends(get_settings)]
ClientDep = Annotated[str, Depends(get_client)]
ManagerDep = Annotated[JobManager, Depends(get_manager)]
StoreDep = Annotated[ResultStore, Depends(get_store)]
SessionDep = Annotated[Session, Depends(get_session)]
EndedJobsDep = Annotated[EndedJobs, Depends(get_ended_jobs)]


def get_job(
    session: SessionDep, job_id: Annotated[str, Path(description="Job id, or 8 or more of its first characters")]
) -> JobRow:
    """The job named in the path, or 404."""
    return find(session, JobRow, job_id, "job")


JobDep = Annotated[JobRow, Depends(get_job)]
