"""Errors the API answers with: ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}`` or a plain
message; the one place that maps the service's own errors (:mod:`app.api.exceptions`) to HTTP."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from app.api.exceptions import InvalidFields, JobConflict, NotFound, QueueFull, ServiceError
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


def field_errors(status: int, errors: Sequence[tuple[Sequence[str | int], str]], kind: str) -> ApiError:
    """An error naming each field (``loc``) and the reason (``msg``), as FastAPI's own 422s do."""
    return ApiError(status, [{"loc": ["body", *loc], "msg": msg, "type": kind} for loc, msg in errors])


def config_errors(exc: ConfigError, prefix: Sequence[str | int] = ("config",)) -> ApiError:
    """A 422 from a :class:`ConfigError`; each ``loc`` ends with the dotted config field."""
    return field_errors(422, [((*prefix, field), msg) for field, msg in exc.errors], "config_error")


def http_error(exc: ServiceError) -> ApiError:
    """The HTTP answer to a refusal of the service."""
    if isinstance(exc, InvalidFields):
        return field_errors(422, exc.errors, exc.kind)
    if isinstance(exc, QueueFull):
        return ApiError(429, str(exc), {"Retry-After": str(exc.retry_after_s)})
    if isinstance(exc, NotFound):
        return not_found(str(exc))
    if isinstance(exc, JobConflict):
        return ApiError(409, str(exc))
    return ApiError(400, str(exc))


async def handle_api_error(_request: Request, exc: Exception) -> JSONResponse:
    error = http_error(exc) if isinstance(exc, ServiceError) else exc
    assert isinstance(error, ApiError)
    return JSONResponse({"detail": error.detail}, status_code=error.status, headers=error.headers)


def add_error_handlers(app: FastAPI) -> None:
    """Answer :class:`ApiError` and every :class:`ServiceError` as JSON with its status code."""
    app.add_exception_handler(ApiError, handle_api_error)
    app.add_exception_handler(ServiceError, handle_api_error)
