"""Public views of stored rows that need more than the row itself: a job's re-runs, and the pages of
comparisons and sweeps with their progress and scenario."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any, TypeVar

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.api.db import ComparisonRow, JobRow, SweepRow
from app.api.manager import JobManager
from app.api.schemas import GroupStatus, JobPublic
from app.api.tables import group_status
from app.messages import ENDED


def job_publics(session: Session, rows: Sequence[JobRow], manager: JobManager) -> list[JobPublic]:
    """``rows`` as the API shows them, each with the jobs that re-run it (one query for all)."""
    reruns: dict[str, list[str]] = defaultdict(list)
    query = select(JobRow.rerun_of, JobRow.id).where(JobRow.rerun_of.in_([row.id for row in rows]))
    for original, rerun in session.execute(query.order_by(JobRow.created_at, JobRow.id)):
        reruns[str(original)].append(rerun)
    return [
        JobPublic.from_row(row, reruns[row.id], manager.live_progress(row.id), manager.compiling.get(row.id))
        for row in rows
    ]


class _Group:
    """What a list shows of one comparison or sweep, gathered from its jobs."""

    def __init__(self) -> None:
        self.statuses: list[str] = []
        self.scenario = ""

    @property
    def status(self) -> GroupStatus:
        return group_status(self.statuses)

    def summary(self, row: ComparisonRow | SweepRow) -> dict[str, Any]:
        """The fields every list entry has."""
        done = sum(s in ENDED for s in self.statuses)
        return {
            "id": row.id,
            "created_at": row.created_at,
            "status": self.status,
            "scenario": self.scenario,
            "count": len(self.statuses),
            "done": done,
        }


Group = TypeVar("Group", ComparisonRow, SweepRow)


def group_page(
    session: Session, model: type[Group], status: GroupStatus | None, scenario: str | None, offset: int, limit: int
) -> tuple[list[tuple[Group, _Group]], int]:
    """A page of the comparisons (or sweeps) matching the filters, newest first, each with what its
    jobs say of it, and how many match. Two queries over the jobs, whatever the number of groups."""
    column = JobRow.comparison_id if model is ComparisonRow else JobRow.sweep_id
    groups: dict[str, _Group] = defaultdict(_Group)
    counts = select(column, JobRow.status, func.count()).where(column.is_not(None)).group_by(column, JobRow.status)
    for group_id, job_status, n in session.execute(counts):
        groups[str(group_id)].statuses += [job_status] * n
    firsts = select(column, JobRow.config).where(column.is_not(None), JobRow.position == 0)
    for group_id, config in session.execute(firsts):
        groups[str(group_id)].scenario = config["name"]
    rows = session.scalars(select(model).order_by(model.created_at.desc(), model.id))
    matching = [
        (row, groups[row.id])
        for row in rows
        if (status is None or groups[row.id].status == status)
        and (scenario is None or groups[row.id].scenario == scenario)
    ]
    return matching[offset : offset + limit], len(matching)
