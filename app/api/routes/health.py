"""GET /api/health: is the service up, and how busy; the words of job statuses and events, declared once."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ManagerDep
from app.api.schemas import HealthPublic
from app.simulate import event_meanings
from app.version import code_version

router = APIRouter(tags=["health"])


@router.get("/health", response_model=HealthPublic)
async def health(manager: ManagerDep) -> HealthPublic:
    return HealthPublic(
        status="ok",
        version=code_version(),
        executor=manager.executor.name,
        workers=manager.executor.capacity,
        queued=len(manager.pending),
        running=len(manager.running),
        events=event_meanings(),
    )
