"""One router per resource, aggregated once in :data:`api_router`."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import comparisons, health, jobs, live, presets, sweeps, ws

api_router = APIRouter()
for module in (health, presets, jobs, live, comparisons, sweeps):
    api_router.include_router(module.router, prefix="/api")
api_router.include_router(ws.router)
