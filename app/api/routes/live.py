"""POST /api/jobs/{id}/updates: live config edits of a running job (recorded in its events)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import JobDep, ManagerDep
from app.api.exceptions import InvalidFields
from app.api.schemas import LiveUpdateCreate, LiveUpdatePublic, errors
from app.api.streams import JobStream
from app.config.live import refused_once_started

router = APIRouter(prefix="/jobs", tags=["jobs"])


def transition_started(stream: JobStream | None) -> float | None:
    """The time (s) of the first streamed frame past the search phase of a running job; None if none is."""
    past = (frame["t"] for frame in (stream.history if stream is not None else ()) if frame["phase"] > 0)
    return next(past, None)


@router.post("/{job_id}/updates", response_model=LiveUpdatePublic, responses=errors(404, 409))
async def update_job(job: JobDep, body: LiveUpdateCreate, manager: ManagerDep) -> LiveUpdatePublic:
    """Gains, weights, bounds, the disturbance and not-yet-passed k_T1/k_T2 apply from the job's next
    samples (a ``config_updated`` event); if any field needs a restart, nothing is sent and the answer
    says so (``restart_needed``). 409 if the job is not running; 422 naming invalid fields, and
    ``allocator.trigger`` or ``allocator.signal_range`` once the job's transition has started."""
    started = transition_started(manager.streams.get(job.id)) if job.status == "running" else None
    refused = refused_once_started(body.overrides, started)
    if refused:
        raise InvalidFields([(("overrides", field), why) for field, why in refused], "config_error")
    result = manager.update(job.id, body.overrides)
    return LiveUpdatePublic(
        job_id=job.id,
        sent=result.sent,
        restart_needed=bool(result.restart),
        live=result.live,
        restart=result.restart,
        k_next=result.k_next,
    )
