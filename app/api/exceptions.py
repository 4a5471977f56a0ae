"""What the job service refuses, in its own terms: no HTTP here (:mod:`app.api.errors` maps each
kind to a status code, in one place)."""

from __future__ import annotations

from collections.abc import Sequence

Loc = Sequence[str | int]  # where in the request a bad value is, e.g. ("overrides", "fttsmc.k1")


class ServiceError(Exception):
    """A request the job manager or a sweep refuses; ``str(exc)`` says why."""


class NotFound(ServiceError):
    """No job, comparison or sweep has this id (or the start of it given names several)."""


class JobConflict(ServiceError):
    """The job is in a state that does not allow this (cancel an ended job, delete a running one...)."""


class QueueFull(ServiceError):
    """The queue, or the client's share of it, has no room; try again after ``retry_after_s`` seconds."""

    def __init__(self, why: str, retry_after_s: int) -> None:
        super().__init__(why)
        self.retry_after_s = retry_after_s


class InvalidFields(ServiceError):
    """Values the request gives that cannot be used: each with where it is (``loc``) and why."""

    def __init__(self, errors: Sequence[tuple[Loc, str]], kind: str) -> None:
        super().__init__("; ".join(f"{'.'.join(map(str, loc))}: {msg}" for loc, msg in errors))
        self.errors = list(errors)
        self.kind = kind
