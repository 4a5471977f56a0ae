"""The job service's database: jobs, their events, comparisons and sweeps (SQLAlchemy 2 ORM).

SQLite in the data dir by default; any SQLAlchemy URL (``postgresql://...``) works the same.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import JSON, ForeignKey, String, create_engine, event
from sqlalchemy.engine import Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, relationship, sessionmaker

from app.messages import JobStatus


def utcnow() -> datetime:
    """Naive UTC now (SQLite keeps no time zone; every stored time is UTC)."""
    return datetime.now(UTC).replace(tzinfo=None)


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict[Any, Any]] = {dict[str, Any]: JSON, list[Any]: JSON}


class JobRow(Base):
    """One simulation run: what was asked, its state, and its measures once done."""

    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    status: Mapped[JobStatus] = mapped_column(String(16), index=True)
    created_at: Mapped[datetime]
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    progress: Mapped[float] = mapped_column(default=0.0)
    reason: Mapped[str] = mapped_column(default="")
    request: Mapped[dict[str, Any]]
    config: Mapped[dict[str, Any]]
    figures: Mapped[bool] = mapped_column(default=True)
    metrics: Mapped[dict[str, Any] | None]
    version: Mapped[str | None]
    comparison_id: Mapped[str | None] = mapped_column(ForeignKey("comparisons.id", ondelete="SET NULL"), index=True)
    sweep_id: Mapped[str | None] = mapped_column(ForeignKey("sweeps.id", ondelete="SET NULL"), index=True)
    point: Mapped[dict[str, Any] | None]  # a sweep job's parameter values
    position: Mapped[int] = mapped_column(default=0)  # order within its comparison or sweep
    rerun_of: Mapped[str | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"), index=True)
    events: Mapped[list[EventRow]] = relationship(
        back_populates="job", cascade="all, delete-orphan", order_by="EventRow.k", passive_deletes=True
    )


class EventRow(Base):
    """Something a run recorded (an infeasible HMPC step, a failure), at sample ``k``."""

    __tablename__ = "events"

    id: Mapped[int] = mapped_column(primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    k: Mapped[int]
    t: Mapped[float]
    kind: Mapped[str] = mapped_column(String(64))
    detail: Mapped[str]
    job: Mapped[JobRow] = relationship(back_populates="events")


class ComparisonRow(Base):
    """One scenario run with several controllers."""

    __tablename__ = "comparisons"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    created_at: Mapped[datetime]
    request: Mapped[dict[str, Any]]
    controllers: Mapped[list[Any]]
    metrics: Mapped[list[Any]]  # names of the measures in the side-by-side table


class SweepRow(Base):
    """A grid or seeded Monte Carlo over numeric config fields."""

    __tablename__ = "sweeps"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    created_at: Mapped[datetime]
    request: Mapped[dict[str, Any]]
    fields: Mapped[list[Any]]
    metrics: Mapped[list[Any]]


class Database:
    """An engine and its session factory; tables are created on :meth:`create_all`."""

    def __init__(self, url: str) -> None:
        sqlite = url.startswith("sqlite")
        self.engine: Engine = create_engine(url, connect_args={"check_same_thread": False} if sqlite else {})
        if sqlite:
            event.listen(self.engine, "connect", _sqlite_pragmas)
        self.sessions = sessionmaker(self.engine, expire_on_commit=False)

    def create_all(self) -> None:
        Base.metadata.create_all(self.engine)

    def session(self) -> Session:
        return self.sessions()

    def dispose(self) -> None:
        self.engine.dispose()


def _sqlite_pragmas(connection: Any, _record: Any) -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=5000")
    cursor.close()
