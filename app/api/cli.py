"""``uuv serve``: start the job service (wired into app/cli.py as a subcommand).

Every option's default and help come from :class:`~app.api.settings.Settings`, the one place they
are declared; an option left out is left to ``Settings``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from app.api.settings import Settings

TOKEN_ENV = "UUV_API_TOKEN"  # where the API token is read from when --api-token is not given
# on SIGTERM or Ctrl-C, how long open requests and websockets get before the app stops (its workers
# then get app.api.executors.STOP_JOIN_S, and their running jobs are marked interrupted)
STOP_GRACE_S = 5


def _default(name: str) -> Any:
    return Settings.model_fields[name].get_default(call_default_factory=False)


def _help(name: str, extra: str = "") -> str:
    """The field's description with its default, as ``--help`` shows it."""
    field = Settings.model_fields[name]
    default = "one per core" if field.default_factory is not None else _default(name)
    return f"{field.description}{extra}" + ("" if default is None else f" (default: {default})")


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``uuv serve``; each is a :class:`Settings` field of the same name."""
    parser.add_argument("--host", help=_help("host"))
    parser.add_argument("--port", type=int, help=_help("port"))
    parser.add_argument("--scene-port", type=int, help=_help("scene_port"))
    parser.add_argument("--scene-host", help=_help("scene_host"))
    parser.add_argument("--no-scene", action="store_true", help="do not start the 3D scene server")
    parser.add_argument("--data-dir", type=Path, help=_help("data_dir"))
    parser.add_argument("--workers", type=int, help=_help("workers"))
    parser.add_argument("--executor", choices=("local", "dask"), help=_help("executor"))
    parser.add_argument("--scheduler", help=_help("scheduler", ", with --executor dask"))
    parser.add_argument("--database-url", help=_help("database_url"))
    parser.add_argument("--max-body-bytes", type=int, help=_help("max_body_bytes"))
    parser.add_argument("--max-queue", type=int, help=_help("max_queue"))
    parser.add_argument("--max-jobs-per-client", type=int, help=_help("max_jobs_per_client"))
    parser.add_argument("--max-sweep-jobs", type=int, help=_help("max_sweep_jobs"))
    parser.add_argument(
        "--keep-days", type=int, metavar="N", help=_help("keep_days", "; checked at start, then hourly")
    )
    parser.add_argument(
        "--api-token",
        help=f"{Settings.model_fields['api_token'].description} (Authorization: Bearer TOKEN; websockets "
        f"may use ?token=TOKEN); default: the {TOKEN_ENV} environment variable; "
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


OPTIONS = (
    "host",
    "port",
    "scene_port",
    "scene_host",
    "data_dir",
    "workers",
    "executor",
    "scheduler",
    "database_url",
    "max_body_bytes",
    "max_queue",
    "max_jobs_per_client",
    "max_sweep_jobs",
    "keep_days",
)


def settings_from_args(args: argparse.Namespace) -> Settings:
    """The settings the options ask for; an option not given takes the ``Settings`` default."""
    values: dict[str, Any] = {name: getattr(args, name) for name in OPTIONS if getattr(args, name) is not None}
    token = args.api_token or os.environ.get(TOKEN_ENV)
    if token:
        values["api_token"] = token
    return Settings(**values, scene=not args.no_scene, insecure=args.insecure, cors_origins=tuple(args.cors_origin))


def scene_link(settings: Settings) -> str:
    """The URL that opens the 3D scene: through the API's door, which keeps the token in a cookie
    (app/api/scene_door.py). The token itself is not printed: logs are read by more people than it is."""
    host = {"0.0.0.0": "<this host>", "::": "<this host>"}.get(settings.host, settings.host)
    if ":" in host:
        host = f"[{host}]"  # an IPv6 literal
    return f"http://{host}:{settings.port}/scene" + ("?token=<the API token>" if settings.api_token is not None else "")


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
    problem = upgrade_database(settings)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        return 1
    if settings.scene:
        print(f"3D scene: open {scene_link(settings)}", file=sys.stderr)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        ws_max_size=settings.max_body_bytes,
        timeout_graceful_shutdown=STOP_GRACE_S,
    )
    return 0


def upgrade_database(settings: Settings) -> str | None:
    """Create or migrate the database before serving (the app's start does it again, a no-op then);
    what stands in the way, in words, or None."""
    from sqlalchemy.exc import SQLAlchemyError

    from app.api.db import Database, engine_url
    from app.api.migrations import SchemaTooNew

    url = settings.resolved_database_url
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        db = Database(url)
        try:
            before, after = db.upgrade()
        finally:
            db.dispose()
    except SchemaTooNew as exc:
        return str(exc)
    except (SQLAlchemyError, ModuleNotFoundError, OSError) as exc:
        where = engine_url(url).render_as_string(hide_password=True) if "://" in url else url
        return f"cannot open the database {where}: {str(exc).splitlines()[0]}"
    if before != after:
        print(f"database schema upgraded from revision {before or '(none)'} to {after}", file=sys.stderr)
    return None
