"""The job service's database: jobs, their events, comparisons and sweeps (SQLAlchemy 2 ORM).

SQLite in the data dir by default, or PostgreSQL (``postgresql://`` or ``postgresql+psycopg://``,
both through psycopg 3); see docs/database.md. The schema is made and upgraded by the revisions in
:mod:`app.api.migrations`, never by ``create_all``.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import JSON, ForeignKey, String, create_engine, event
from sqlalchemy.engine import URL, Connection, Engine, make_url
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, relationship, sessionmaker

from app.messages import JobStatus, StudyPoint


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
    # what the run adds to a docking study (app.messages.StudyPoint); loaded only when asked for
    study: Mapped[StudyPoint | None] = mapped_column(JSON, deferred=True)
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
    """An engine and its session factory; :meth:`upgrade` brings the schema to this code's revision."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine: Engine = make_engine(url)
        self.sessions = sessionmaker(self.engine, expire_on_commit=False)

    def upgrade(self) -> tuple[str | None, str]:
        """Create or migrate the schema (see :func:`app.api.migrations.upgrade`); revisions before and after."""
        from app.api.migrations import upgrade  # the migrations import this module's models

        return upgrade(self.url)

    def session(self) -> Session:
        return self.sessions()

    def dispose(self) -> None:
        self.engine.dispose()


def engine_url(url: str) -> URL:
    """``url`` as SQLAlchemy reads it; a plain ``postgresql://`` goes through psycopg 3 (SQLAlchemy's
    default for it is psycopg2, not installed)."""
    parsed = make_url(url)
    return parsed.set(drivername="postgresql+psycopg") if parsed.drivername == "postgresql" else parsed


def make_engine(url: str, migrating: bool = False) -> Engine:
    """An engine for ``url``. With ``migrating``, a SQLite transaction takes the write lock at its
    start (BEGIN IMMEDIATE: no other writer interleaves, and the DDL is inside it) with foreign keys
    off (a table copied by a migration is dropped without cascading; see app.api.migrations)."""
    parsed = engine_url(url)
    if parsed.get_backend_name() != "sqlite":
        return create_engine(parsed, pool_pre_ping=True)  # a restarted server's dead connections are replaced
    engine = create_engine(parsed, connect_args={"check_same_thread": False})
    if migrating:
        event.listen(engine, "connect", _sqlite_migration_pragmas)
        event.listen(engine, "begin", _sqlite_begin_immediate)
    else:
        event.listen(engine, "connect", _sqlite_pragmas)
    return engine


def _sqlite_pragmas(connection: Any, _record: Any, foreign_keys: str = "ON") -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA foreign_keys={foreign_keys}")
    cursor.execute("PRAGMA busy_timeout=5000")
    cursor.close()


def _sqlite_migration_pragmas(connection: Any, record: Any) -> None:
    connection.isolation_level = None  # pysqlite would begin only at the first INSERT, after the DDL
    _sqlite_pragmas(connection, record, foreign_keys="OFF")


def _sqlite_begin_immediate(connection: Connection) -> None:
    connection.exec_driver_sql("BEGIN IMMEDIATE")
