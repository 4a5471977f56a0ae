"""A full data disk, named as such: the one test of whether an error means "no space left", and the
HTTP answer (507) when the database cannot be written for want of space.

A job whose result files cannot be written fails with the same words (app/api/worker.py, in the
worker processes: so nothing here imports the web framework or the database layer until asked).
"""

from __future__ import annotations

import errno
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fastapi import FastAPI, Request
    from fastapi.responses import JSONResponse

NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT})  # no space left, or over the disk quota
SQLITE_FULL = "database or disk is full"  # SQLITE_FULL's message
POSTGRES_DISK_FULL = "53100"  # PostgreSQL's SQLSTATE disk_full


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` (an OSError, or a database error) says the disk has no space left."""
    if isinstance(exc, OSError):
        return exc.errno in NO_SPACE
    from sqlalchemy.exc import OperationalError

    if isinstance(exc, OperationalError):
        original = exc.orig
        return SQLITE_FULL in str(original) or getattr(original, "sqlstate", None) == POSTGRES_DISK_FULL
    return False


def disk_full_message(data_dir: Path, what: str) -> str:
    """What a user reads: the disk is full, where the data dir is, what to do."""
    return (
        f"the data disk is full: {what} could not be written to the data dir {data_dir.resolve()}; free space "
        "there (DELETE old jobs, or start with --keep-days) and try again"
    )


def add_disk_full_handler(app: FastAPI, data_dir: Path) -> None:
    """Answer a database write refused for want of space with 507 and those words (other database
    errors stay 500s, with their traceback in the server's log)."""
    from fastapi.responses import JSONResponse
    from sqlalchemy.exc import OperationalError

    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        if is_disk_full(exc):
            return JSONResponse({"detail": disk_full_message(data_dir, "the database")}, status_code=507)
        traceback.print_exception(exc)
        return JSONResponse({"detail": f"database error: {type(exc).__name__}"}, status_code=500)

    app.add_exception_handler(OperationalError, handle)
