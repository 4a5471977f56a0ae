"""``uuv serve``: start the job service (wired into app/cli.py as a subcommand)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from pydantic import ValidationError

from app.api.settings import Settings


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``uuv serve``."""
    parser.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    parser.add_argument("--scene-port", type=int, default=8080, help="3D scene port (default 8080)")
    parser.add_argument("--scene-host", default="127.0.0.1", help="interface the 3D scene binds to (default 127.0.0.1)")
    parser.add_argument("--no-scene", action="store_true", help="do not start the 3D scene server")
    parser.add_argument("--data-dir", type=Path, default=Path("data"), help="database and results (default ./data)")
    parser.add_argument("--workers", type=int, help="worker processes / concurrent jobs (default: one per core)")
    parser.add_argument("--executor", choices=("local", "dask"), default="local", help="where jobs run")
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786 (with --executor dask)")
    parser.add_argument("--database-url", help="SQLAlchemy URL (default sqlite:///<data-dir>/jobs.db)")
    parser.add_argument("--max-body-bytes", type=int, default=1 << 20, help="largest request body (default 1 MiB)")
    parser.add_argument("--max-queue", type=int, default=1000, help="most jobs waiting at once (default 1000)")
    parser.add_argument(
        "--max-jobs-per-client",
        type=int,
        default=500,
        help="most queued plus running jobs of one client IP (default 500)",
    )
    parser.add_argument("--max-sweep-jobs", type=int, default=200, help="most jobs one sweep may create (default 200)")
    parser.add_argument(
        "--api-token",
        default=None,
        help="token every /api and /ws request must carry (Authorization: Bearer TOKEN; websockets "
        "may use ?token=TOKEN); default: the UUV_API_TOKEN environment variable; "
        "required to bind a non-loopback interface",
    )
    parser.add_argument(
        "--insecure",
        action="store_true",
        help="allow a non-loopback --host without an API token (anyone who can reach it can use it)",
    )
    parser.add_argument(
        "--cors-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="a browser origin allowed besides the server's own, e.g. http://localhost:5173 (repeatable)",
    )


def settings_from_args(args: argparse.Namespace) -> Settings:
    values = {
        "host": args.host,
        "port": args.port,
        "scene_port": args.scene_port,
        "data_dir": args.data_dir,
        "scene": not args.no_scene,
        "scene_host": args.scene_host,
        "executor": args.executor,
        "scheduler": args.scheduler,
        "database_url": args.database_url,
        "max_body_bytes": args.max_body_bytes,
        "max_queue": args.max_queue,
        "max_jobs_per_client": args.max_jobs_per_client,
        "max_sweep_jobs": args.max_sweep_jobs,
        "api_token": args.api_token or os.environ.get("UUV_API_TOKEN") or None,
        "insecure": args.insecure,
        "cors_origins": tuple(args.cors_origin),
    }
    if args.workers is not None:
        values["workers"] = args.workers
    return Settings(**values)


def serve_command(args: argparse.Namespace) -> int:
    """Run the service until interrupted; 2 on invalid options."""
    import uvicorn

    from app.api.main import create_app

    try:
        settings = settings_from_args(args)
    except ValidationError as exc:
        for error in exc.errors():
            field = ".".join(str(p) for p in error["loc"]) or "options"
            print(f"error: {field}: {error['msg']}", file=sys.stderr)
        return 2
    if not settings.loopback and settings.api_token is None:
        print(
            f"WARNING: --insecure: serving {settings.host}:{settings.port} WITHOUT an API token; anyone who "
            "can reach this interface can run, cancel and delete jobs and read every result",
            file=sys.stderr,
        )
    elif settings.api_token is not None:
        print("API token required on /api and /ws (health excepted)", file=sys.stderr)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, ws_max_size=settings.max_body_bytes)
    return 0
