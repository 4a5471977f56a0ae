"""Errors the API answers with: ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}`` or a plain message."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import Request
from fastapi.responses import JSONResponse

from app.config.loader import ConfigError


class ApiError(Exception):
    """An HTTP error with a JSON detail (a message, or a list of field errors)."""

    def __init__(self, status: int, detail: Any, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.headers = headers


def not_found(what: str) -> ApiError:
    return ApiError(404, what)


def conflict(why: str) -> ApiError:
    return ApiError(409, why)


def too_many(why: str, retry_after_s: int) -> ApiError:
    """429 with a ``Retry-After`` header (seconds)."""
    return ApiError(429, why, {"Retry-After": str(retry_after_s)})


def field_errors(status: int, errors: Sequence[tuple[Sequence[str | int], str]], kind: str) -> ApiError:
    """An error naming each field (``loc``) and the reason (``msg``), as FastAPI's own 422s do."""
    return ApiError(status, [{"loc": ["body", *loc], "msg": msg, "type": kind} for loc, msg in errors])


def config_errors(exc: ConfigError, prefix: Sequence[str | int] = ("config",)) -> ApiError:
    """A 422 from a :class:`ConfigError`; each ``loc`` ends with the dotted config field."""
    return field_errors(422, [((*prefix, field), msg) for field, msg in exc.errors], "config_error")


async def handle_api_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=exc.headers)
