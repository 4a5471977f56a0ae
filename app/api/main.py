"""The FastAPI app of the job service, built by :func:`create_app` (nothing is built at import time)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from app.api import scene_door
from app.api.db import Database
from app.api.disk import add_disk_full_handler
from app.api.errors import add_error_handlers
from app.api.executors import make_executor
from app.api.limits import BodySizeLimit
from app.api.manager import JobManager
from app.api.routes import api_router
from app.api.security import AccessGuard
from app.api.settings import Settings
from app.api.storage import ResultStore
from app.api.tables import EndedJobs
from app.api.web import mount_web
from app.version import code_version


def create_app(settings: Settings) -> FastAPI:
    """The service for ``settings``; its lifespan owns the database, the workers and the job manager."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        db = Database(settings.resolved_database_url)
        db.upgrade()
        store = ResultStore(settings.jobs_dir)
        manager = JobManager(settings, db, store, make_executor(settings))
        app.state.settings, app.state.db, app.state.store, app.state.manager = settings, db, store, manager
        await manager.start()
        app.state.scene = await asyncio.to_thread(start_scene, settings) if settings.scene else None
        try:
            yield
        finally:
            if app.state.scene is not None:
                await asyncio.to_thread(app.state.scene.stop)
            await manager.stop()
            db.dispose()

    app = FastAPI(
        title="UUV docking simulator: job service",
        version=code_version(),
        description="Run PMPC-FTTSMC simulations as jobs, stream them live, compare controllers, sweep parameters.",
        lifespan=lifespan,
        docs_url=None,  # served by app.api.web from the fastapi-offline wheel, not from a CDN
        redoc_url=None,
    )
    app.state.ended_jobs = EndedJobs()  # what the ended jobs of sweeps add to their tables (app.api.tables)
    add_error_handlers(app)
    add_disk_full_handler(app, settings.data_dir)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(AccessGuard, token=settings.api_token, origins=settings.own_origins)
    # outermost, so that preflights (which carry no token) are answered for the allowed origins only
    app.add_middleware(
        CORSMiddleware,
        allow_origins=list(settings.own_origins),
        allow_credentials=False,
        allow_methods=["GET", "POST", "DELETE"],
        allow_headers=["Authorization", "Content-Type"],
    )
    app.include_router(api_router)
    app.include_router(scene_door.router)
    mount_web(app)
    return app


def start_scene(settings: Settings) -> Any:
    """The 3D scene server (viser, its own thread and port), a client of this service on loopback."""
    from app.scene.server import SceneServer  # viser is imported only when the scene is wanted

    scene = SceneServer(
        settings.loopback_url, host=settings.scene_bind, port=settings.scene_port, api_token=settings.api_token
    )
    scene.start()
    return scene
