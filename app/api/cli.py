"""``uuv serve``: start the job service (wired into app/cli.py as a subcommand)."""

from __future__ import annotations

import argparse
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


def settings_from_args(args: argparse.Namespace) -> Settings:
    values = {
        "host": args.host, "port": args.port, "scene_port": args.scene_port, "data_dir": args.data_dir,
        "scene": not args.no_scene, "scene_host": args.scene_host,
        "executor": args.executor, "scheduler": args.scheduler, "database_url": args.database_url,
        "max_body_bytes": args.max_body_bytes, "max_queue": args.max_queue,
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
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, ws_max_size=settings.max_body_bytes)
    return 0
