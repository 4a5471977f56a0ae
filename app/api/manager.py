"""The job manager: a bounded queue in front of an executor, the jobs' state in the database,
and the live streams of running jobs.

It lives on the server's event loop; executors report to it from any thread through
:meth:`JobManager.report`. Only ``executor.capacity`` jobs are handed out at once, the rest wait
here (in submission order), so a cancelled queued job never reaches a worker. What the workers
report while they run (their start, their progress) is written for every running job together, in
one transaction a second; a job's end at once, its events in one statement.
"""

from __future__ import annotations

import asyncio
import math
import sys
import traceback
import uuid
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import datetime, timedelta
from functools import partial
from typing import Any

from sqlalchemy import insert, select, update
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session

from app.api.db import ComparisonRow, Database, EventRow, JobRow, SweepRow, utcnow
from app.api.exceptions import InvalidFields, JobConflict, NotFound, QueueFull
from app.api.executors import Executor
from app.api.settings import Settings
from app.api.storage import ResultStore
from app.api.streams import JobStream
from app.api.worker import JobSpec
from app.config.live import classify_changes
from app.config.loader import ConfigError, apply_overrides, config_to_dict, in_force, validate
from app.config.schema import RunConfig
from app.messages import ACTIVE, ENDED, CompileStatus, JobStatus, Metrics, Outcome, WorkerMessage, final_message

PROGRESS_SAVE_S = 1.0  # how often the running jobs' start times and progress are written, all in one transaction
UPDATE_LEAD = 50  # fewest samples promised for a live edit to reach the worker (k_T1/k_T2 closer need a restart)
EDIT_REACH_S = 0.5  # wall-clock time budgeted for it to get there: a fast job's lead is what it runs meanwhile
INTERRUPTED = "the server stopped while the job was running; POST /api/jobs/{id}/rerun runs it again"
RETRY_AFTER_S = 5  # what a 429 tells the client to wait before trying again (s)
PRUNE_EVERY_S = 3600.0  # with --keep-days, how often ended jobs past it are deleted


@dataclass(frozen=True)
class NewJob:
    """A job to create: its validated config, the request that asked for it, and options."""

    config: RunConfig
    request: dict[str, Any]
    figures: bool
    point: dict[str, float] | None = None
    rerun_of: str | None = None


@dataclass(frozen=True)
class LiveUpdate:
    """What became of a live edit: sent to the running job (``restart`` empty), or refused as needing a restart."""

    sent: bool
    live: list[str]
    restart: list[str]
    k_next: int


class JobManager:
    """Queues, dispatches, cancels, re-runs and deletes jobs; records what the workers report."""

    def __init__(self, settings: Settings, db: Database, store: ResultStore, executor: Executor) -> None:
        self.settings = settings
        self.db = db
        self.store = store
        self.executor = executor
        self.pending: deque[str] = deque()
        self.running: set[str] = set()
        self.progress: dict[str, float] = {}
        self.compiling: dict[str, CompileStatus] = {}  # a running job still building its native code
        self.streams: dict[str, JobStream] = {}
        self._unsaved: dict[str, dict[str, Any]] = {}  # running job -> columns reported and not yet written
        self.live_configs: dict[str, RunConfig] = {}  # a running job's config with the live edits sent so far
        self.owners: dict[str, str] = {}  # queued or running job -> the client that asked (for its limit)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pruner: asyncio.Task[None] | None = None
        self._saver: asyncio.Task[None] | None = None

    # lifecycle

    async def start(self) -> None:
        """Recover from the last run of the server, start the executor, run what is queued."""
        self._loop = asyncio.get_running_loop()
        self._recover()
        await self.executor.start(self.report)
        self._dispatch()
        self._saver = asyncio.create_task(self._save_every(PROGRESS_SAVE_S))
        if self.settings.keep_days is not None:
            self._pruner = asyncio.create_task(self._prune_every(PRUNE_EVERY_S, self.settings.keep_days))

    async def stop(self) -> None:
        """Stop the executor; jobs still running are marked interrupted (their half-written result
        folders removed), queued ones stay queued."""
        for task in (self._pruner, self._saver):
            if task is not None:
                task.cancel()
        await self.executor.stop()
        self.store.remove_partials()
        self._save_unsaved()
        with self.db.session() as session, session.begin():
            for job_id in self.running:
                row = session.get(JobRow, job_id)
                if row is not None:
                    self._interrupt(row)
        for job_id in self.running:
            self._close_stream(job_id, "interrupted", INTERRUPTED.format(id=job_id), None)
        self.running.clear()
        self._loop = None

    def _recover(self) -> None:
        with self.db.session() as session, session.begin():
            for row in session.scalars(select(JobRow).where(JobRow.status == "running")):
                self._interrupt(row)
            queued = session.scalars(select(JobRow.id).where(JobRow.status == "queued").order_by(JobRow.created_at))
            for job_id in queued:
                self._enqueue(job_id)

    @staticmethod
    def _interrupt(row: JobRow) -> None:
        row.status, row.reason, row.finished_at = "interrupted", INTERRUPTED.format(id=row.id), utcnow()

    # requests

    def create(
        self, jobs: Sequence[NewJob], group: ComparisonRow | SweepRow | None = None, client: str = "unknown"
    ) -> list[JobRow]:
        """Store and queue ``jobs`` (all or none), in one group if given; :class:`QueueFull` if the
        queue, or the client's share of it, has no room."""
        self._require_room(len(jobs), client)
        now = utcnow()
        rows = [
            JobRow(
                id=uuid.uuid4().hex,
                status="queued",
                created_at=now,
                progress=0.0,
                reason="",
                request=job.request,
                config=config_to_dict(job.config),
                figures=job.figures,
                point=job.point,
                rerun_of=job.rerun_of,
                comparison_id=group.id if isinstance(group, ComparisonRow) else None,
                sweep_id=group.id if isinstance(group, SweepRow) else None,
                position=position,
            )
            for position, job in enumerate(jobs)
        ]
        with self.db.session() as session, session.begin():
            if group is not None:
                session.add(group)
                session.flush()  # the group's row first: the jobs refer to it
            session.add_all(rows)
        for row in rows:
            self.owners[row.id] = client
            self._enqueue(row.id)
        dispatched = self._dispatch()
        for row in rows:
            if row.id in dispatched:
                row.status, row.started_at = "running", dispatched[row.id]
        return rows

    def cancel(self, job_id: str) -> JobRow:
        """Cancel a queued job at once, or ask a running one to stop (it ends as ``cancelled``)."""
        with self.db.session() as session, session.begin():
            row = self._get(session, job_id)
            if row.status == "queued":
                self.pending.remove(job_id)
                row.status, row.reason, row.finished_at = "cancelled", "cancelled before it started", utcnow()
                self._close_stream(job_id, row.status, row.reason, None)
            elif row.status == "running":
                self.executor.cancel(job_id)
            else:
                raise JobConflict(f"job {job_id} has already ended ({row.status})")
        return row

    def rerun(self, job_id: str, client: str = "unknown") -> JobRow:
        """A new job that runs an ended one again: the same config, edit schedule and options, and
        ``rerun_of`` naming it; the original is left as it was."""
        with self.db.session() as session:
            original = self._get(session, job_id)
            if original.status in ACTIVE:
                raise JobConflict(f"job {job_id} is {original.status}; only an ended job can be re-run")
            again = NewJob(validate(original.config), original.request, original.figures, rerun_of=original.id)
        (row,) = self.create([again], client=client)
        return row

    def delete(self, job_id: str) -> None:
        """Remove an ended job, its events and its files."""
        with self.db.session() as session, session.begin():
            row = self._get(session, job_id)
            if row.status in ACTIVE:
                raise JobConflict(f"job {job_id} is {row.status}; cancel it before deleting it")
            session.delete(row)
        self.store.remove(job_id)

    def prune(self, ended_before: datetime) -> int:
        """Delete the jobs that ended before ``ended_before`` (UTC), their events and files, and the
        comparisons and sweeps left with no job; how many jobs were deleted."""
        with self.db.session() as session, session.begin():
            old = select(JobRow).where(JobRow.status.in_(ENDED), JobRow.finished_at < ended_before)
            ids = [row.id for row in session.scalars(old)]
            for job_id in ids:
                session.delete(session.get(JobRow, job_id))
            session.flush()
            for group in (ComparisonRow, SweepRow):
                column = JobRow.comparison_id if group is ComparisonRow else JobRow.sweep_id
                empty = select(group).where(
                    group.created_at < ended_before, ~select(JobRow.id).where(column == group.id).exists()
                )
                for row in session.scalars(empty):
                    session.delete(row)
        for job_id in ids:
            self.store.remove(job_id)
        return len(ids)

    async def _prune_every(self, period_s: float, keep_days: int) -> None:
        """Prune the jobs older than ``keep_days`` now, then every ``period_s``."""
        while True:
            try:
                self.prune(utcnow() - timedelta(days=keep_days))
            except Exception:  # noqa: BLE001 - a failed pass (the database busy, the disk full) is retried next time
                traceback.print_exc()
            await asyncio.sleep(period_s)

    def update(self, job_id: str, overrides: dict[str, Any]) -> LiveUpdate:
        """Send dotted overrides to a running job, if it can take them from its next samples.

        :class:`InvalidFields` naming the fields if they are invalid, :class:`JobConflict` if the job
        is not running. Edits that need a restart (see :func:`app.config.live.classify_changes`) are
        not sent; the answer lists them. The run applies what is sent at its next callback and
        records it in its edit schedule (``edits`` of its config, stored when it ends).
        """
        with self.db.session() as session:
            row = self._get(session, job_id)
            if job_id not in self.running:
                raise JobConflict(f"job {job_id} is {row.status}; only a running job takes live edits")
            submitted = validate(row.config)
            paced = (row.request or {}).get("pace") or 0.0
        stream = self.streams.get(job_id)
        last_t, pace, age = stream.position() if stream is not None else (0.0, 0.0, 0.0)
        pace = pace or paced  # before the stream has measured it (an unwatched job reports a few times a second)
        k_now = round((last_t + pace * age) / submitted.T) + 1  # where the job is by now, at its recent pace
        k_next = k_now + max(UPDATE_LEAD, math.ceil(pace * EDIT_REACH_S / submitted.T))
        current = self.live_configs.get(job_id) or in_force(submitted, before=k_next)  # its schedule so far
        try:
            new = apply_overrides(current, overrides)
        except ConfigError as exc:
            raise InvalidFields([(("overrides", field), msg) for field, msg in exc.errors], "config_error") from None
        live, restart = classify_changes(current, new, k_next)
        if restart:
            return LiveUpdate(False, live, restart, k_next)
        if not self.executor.update(job_id, dict(overrides)):
            raise JobConflict(f"job {job_id} cannot take live edits on the {self.executor.name} executor; restart it")
        self.live_configs[job_id] = new
        return LiveUpdate(True, live, restart, k_next)

    def live_progress(self, job_id: str) -> float | None:
        return self.progress.get(job_id)

    @staticmethod
    def _get(session: Session, job_id: str) -> JobRow:
        row = session.get(JobRow, job_id)
        if row is None:
            raise NotFound(f"no job {job_id!r}")
        return row

    def _require_room(self, n: int, client: str) -> None:
        """:class:`QueueFull` when ``n`` more jobs would overfill the queue, or the client's queued plus
        running jobs."""
        if len(self.pending) + n > self.settings.max_queue:
            raise QueueFull(
                f"the job queue is full ({len(self.pending)} waiting, limit {self.settings.max_queue}, "
                f"{n} asked); try again in {RETRY_AFTER_S} s",
                RETRY_AFTER_S,
            )
        mine = sum(owner == client for owner in self.owners.values())
        limit = self.settings.max_jobs_per_client
        if mine + n > limit:
            raise QueueFull(
                f"client {client} has {mine} jobs queued or running (limit {limit}, {n} asked); "
                f"try again in {RETRY_AFTER_S} s, when some have ended",
                RETRY_AFTER_S,
            )

    def _enqueue(self, job_id: str) -> None:
        self.pending.append(job_id)
        self.streams[job_id] = JobStream(self.settings.history_frames, on_watch=partial(self._watch, job_id))

    def _watch(self, job_id: str, watched: bool) -> None:
        """A client started (or the last one stopped) following the job: tell it if it runs."""
        if job_id in self.running:
            self.executor.watch(job_id, watched)

    def _dispatch(self) -> dict[str, datetime]:
        """Hand queued jobs to free workers (marked running in one transaction); the ids handed out,
        with their start time."""
        if not self.pending or len(self.running) >= self.executor.capacity:
            return {}
        with self.db.session() as session, session.begin():
            claimed = self._claim(session)
        self._hand_out([spec for spec, _ in claimed])
        return {spec.job_id: started for spec, started in claimed}

    def _claim(self, session: Session) -> list[tuple[JobSpec, datetime]]:
        """Take queued jobs for the free workers and mark them running in ``session``; their specs and
        start times (the worker's "started" message refines them)."""
        claimed: list[tuple[JobSpec, datetime]] = []
        while self.pending and len(self.running) + len(claimed) < self.executor.capacity:
            job_id = self.pending.popleft()
            row = session.get(JobRow, job_id)
            if row is None or row.status != "queued":
                continue
            row.status, row.started_at = "running", utcnow()
            spec = JobSpec(
                job_id,
                row.config,
                str(self.store.job_dir(job_id)),
                row.figures,
                self.settings.frame_hz,
                pace=(row.request or {}).get("pace"),
            )
            claimed.append((spec, row.started_at))
        return claimed

    def _hand_out(self, specs: list[JobSpec]) -> None:
        """Send claimed jobs to the executor (once their claim is stored)."""
        for spec in specs:
            self.running.add(spec.job_id)
            self.progress[spec.job_id] = 0.0
            self.executor.submit(spec)
            if self.streams[spec.job_id].watched:  # a client came while it was queued
                self.executor.watch(spec.job_id, True)

    # reports from the executor

    def report(self, message: WorkerMessage) -> None:
        """Thread-safe entry for executor messages (see :mod:`app.messages`)."""
        loop = self._loop
        if loop is None:
            return
        try:
            loop.call_soon_threadsafe(self._handle, message)
        except RuntimeError:
            pass  # the loop closed while shutting down; the job is marked interrupted

    def _handle(self, message: WorkerMessage) -> None:
        job_id = message["job"]
        if job_id not in self.running:
            return  # a late message about a job that ended already
        if message["kind"] == "started":
            self._unsaved.setdefault(job_id, {})["started_at"] = utcnow()
        elif message["kind"] == "compiling":
            self.compiling[job_id] = message["status"]
        elif message["kind"] == "progress":
            self.compiling.pop(job_id, None)
            self.progress[job_id] = message["progress"]
            self.streams[job_id].publish(message["frame"], message["progress"], message["earlier"])
            self._unsaved.setdefault(job_id, {})["progress"] = message["progress"]
        elif message["kind"] == "finished":
            self._finish(job_id, message["outcome"])

    async def _save_every(self, period_s: float) -> None:
        """Write what the running jobs reported every ``period_s``."""
        while True:
            await asyncio.sleep(period_s)
            try:
                self._save_unsaved()
            except SQLAlchemyError:  # the database refused (a full disk): the next pass writes newer values
                traceback.print_exc()

    def _save_unsaved(self) -> None:
        """Write the start times and progress reported since the last call, for every job in one transaction."""
        unsaved, self._unsaved = self._unsaved, {}
        if not unsaved:
            return
        with self.db.session() as session, session.begin():
            for job_id, values in unsaved.items():
                session.execute(update(JobRow).where(JobRow.id == job_id).values(**values))

    def _finish(self, job_id: str, outcome: Outcome) -> None:
        """Store how the job ended and claim the next queued ones in the same transaction (one commit
        between a worker's last report and its next job), then close the job's stream and hand them out."""
        self.running.discard(job_id)
        progress = 1.0 if outcome["status"] == "succeeded" else self.progress.get(job_id, 0.0)
        unsaved = self._unsaved.pop(job_id, {})
        claimed: list[tuple[JobSpec, datetime]] = []
        try:
            with self.db.session() as session, session.begin():
                row = session.get(JobRow, job_id)
                if row is not None:
                    for name, value in unsaved.items():
                        setattr(row, name, value)
                    row.status, row.reason, row.metrics = outcome["status"], outcome["reason"], outcome["metrics"]
                    row.version, row.progress, row.finished_at = outcome["version"], progress, utcnow()
                    row.study = outcome.get("study")  # the sweep's study reads it, not the job's files
                    if outcome["edits"] is not None:  # the config as submitted, with the schedule it ran
                        row.config = {**row.config, "edits": outcome["edits"]}
                    if outcome["events"]:  # in one statement: a run may record hundreds
                        events = [{"job_id": job_id, **asdict(event)} for event in outcome["events"]]
                        session.execute(insert(EventRow), events)
                claimed = self._claim(session)
        except SQLAlchemyError as exc:  # the database refused the write (a full disk): the queue goes on
            self.pending.extendleft(reversed([spec.job_id for spec, _ in claimed]))  # their claim was rolled back
            claimed = []
            print(
                f"job {job_id} ended {outcome['status']}, but that could not be stored ({exc}); it stays "
                "running in the database until a restart marks it interrupted",
                file=sys.stderr,
            )
        finally:
            self._close_stream(job_id, outcome["status"], outcome["reason"], outcome["metrics"])
            if claimed:
                self._hand_out([spec for spec, _ in claimed])
            else:
                self._dispatch()

    def _close_stream(self, job_id: str, status: JobStatus, reason: str, metrics: Metrics | None) -> None:
        self.owners.pop(job_id, None)
        self.progress.pop(job_id, None)
        self.compiling.pop(job_id, None)
        self._unsaved.pop(job_id, None)
        self.live_configs.pop(job_id, None)
        stream = self.streams.pop(job_id, None)
        if stream is not None:
            stream.close(final_message(status, reason, metrics))
