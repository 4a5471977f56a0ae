"""The job service's settings: one frozen object, built from the command line (or by a test)."""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class Settings(BaseModel):
    """Everything the service needs to start; nothing is read from the environment behind your back."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = Field("127.0.0.1", description="Interface the HTTP server binds to")
    port: int = Field(8000, ge=0, le=65535, description="HTTP port")
    scene: bool = Field(False, description="Start the 3D scene server (viser) with the app (`uuv serve` does)")
    scene_host: str | None = Field(
        None, description="Interface the 3D scene server binds to; default: the one --host names"
    )
    scene_port: int = Field(8080, ge=1, le=65535, description="Port of the 3D scene server")
    data_dir: Path = Field(Path("data"), description="Database file (by default) and job result folders")
    workers: int = Field(
        default_factory=lambda: os.cpu_count() or 1,
        ge=1,
        le=256,
        description="Local worker processes (local executor) or concurrent jobs (dask)",
    )
    executor: Literal["local", "dask"] = Field("local", description="Where jobs run")
    scheduler: str | None = Field(None, description="Dask scheduler address, e.g. tcp://host:8786")
    database_url: str | None = Field(None, description="SQLAlchemy URL; default sqlite:///<data_dir>/jobs.db")
    max_body_bytes: int = Field(1 << 20, ge=1024, description="Largest request body accepted (bytes)")
    max_queue: int = Field(1000, ge=1, description="Most jobs waiting to run at once")
    max_sweep_jobs: int = Field(1000, ge=1, description="Most jobs one sweep may create")
    max_jobs_per_client: int = Field(1000, ge=1, description="Most queued plus running jobs of one client (by IP)")
    api_token: str | None = Field(
        None, min_length=12, repr=False, description="Bearer token every /api and /ws route requires (health excepted)"
    )
    insecure: bool = Field(False, description="Allow a non-loopback bind without an API token")
    keep_days: int | None = Field(
        None, ge=1, description="Delete ended jobs (records and files) that ended more than N days ago"
    )
    cors_origins: tuple[str, ...] = Field((), description="Browser origins allowed besides the server's own")
    frame_hz: float = Field(100.0, gt=0, le=1000, description="Most frames per second a running job streams")
    history_frames: int = Field(4000, ge=10, description="Frames kept per running job for late joiners")

    @model_validator(mode="after")
    def _scheduler_for_dask(self) -> Settings:
        if self.executor == "dask" and not self.scheduler:
            raise ValueError("--executor dask needs --scheduler ADDR (e.g. tcp://127.0.0.1:8786)")
        return self

    @model_validator(mode="after")
    def _token_off_loopback(self) -> Settings:
        if not self.loopback and self.api_token is None and not self.insecure:
            raise ValueError(
                f"binding {self.host} (not loopback) needs an API token: --api-token TOKEN or "
                "UUV_API_TOKEN, or --insecure to serve without one"
            )
        if self.scene and not is_loopback(self.scene_bind) and self.api_token is None and not self.insecure:
            raise ValueError(
                f"binding the 3D scene server to {self.scene_bind} (not loopback) needs an API token "
                "(--api-token TOKEN or UUV_API_TOKEN), or --insecure to serve it without one"
            )
        return self

    @property
    def scene_bind(self) -> str:
        """The interface the 3D scene binds to: ``scene_host``, or the API's own."""
        return self.scene_host or self.host

    @property
    def loopback(self) -> bool:
        """The HTTP server binds a loopback interface only (127.0.0.0/8, ::1 or localhost)."""
        return is_loopback(self.host)

    @property
    def own_origins(self) -> tuple[str, ...]:
        """Browser origins of this server on its own host, plus those allowed with ``--cors-origin``."""
        hosts = {"127.0.0.1", "localhost"} if self.loopback else {self.host}
        return tuple(sorted(f"http://{h}:{self.port}" for h in hosts)) + self.cors_origins

    @property
    def resolved_database_url(self) -> str:
        """The database URL, defaulting to a SQLite file in the data dir."""
        return self.database_url or f"sqlite:///{(self.data_dir / 'jobs.db').resolve()}"

    @property
    def loopback_url(self) -> str:
        """Base URL of this service as seen from its own host (the 3D scene is its client)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::", "localhost") else self.host
        return f"http://{host}:{self.port}"

    @property
    def jobs_dir(self) -> Path:
        """Folder holding one result folder per job."""
        return self.data_dir / "jobs"


def is_loopback(host: str) -> bool:
    """Whether ``host`` names a loopback interface; a host name other than localhost does not count."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
