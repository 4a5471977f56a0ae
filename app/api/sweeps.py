"""A sweep request's points (app.config.points), with the service's limit and its errors located in
the request body (``parameters[i]``)."""

from __future__ import annotations

import math

from app.api.exceptions import InvalidFields
from app.api.schemas import SweepCreate
from app.config.loader import ConfigError
from app.config.points import Point, Range, check_ranges, field_kinds, grid_points, monte_carlo_points
from app.config.schema import RunConfig


def _located(exc: ConfigError, request: SweepCreate, leaf: tuple[str, ...]) -> InvalidFields:
    index = {p.field: i for i, p in enumerate(request.parameters)}
    return InvalidFields([(("parameters", index[field], *leaf), msg) for field, msg in exc.errors], "sweep_error")


def check_fields(request: SweepCreate, base: RunConfig) -> dict[str, bool]:
    """For each swept field, whether it is an integer field; :class:`InvalidFields` naming
    ``parameters[i].field`` if one is unknown or not numeric, ``parameters[i]`` if its Monte Carlo
    range holds no integer."""
    try:
        integer = field_kinds(base, [p.field for p in request.parameters])
    except ConfigError as exc:
        raise _located(exc, request, ("field",)) from None
    if request.mode == "monte_carlo":
        try:
            check_ranges(_ranges(request), integer)
        except ConfigError as exc:
            raise _located(exc, request, ()) from None
    return integer


def _ranges(request: SweepCreate) -> list[Range]:
    return [Range(p.field, float(p.low or 0.0), float(p.high or 0.0)) for p in request.parameters]


def sweep_points(request: SweepCreate, integer: dict[str, bool], limit: int) -> list[Point]:
    """Every point of the sweep (field to value); :class:`InvalidFields` when there are more than ``limit``."""
    if request.mode == "grid":
        size = math.prod(len(p.values or ()) for p in request.parameters)
        if size > limit:
            raise _too_large("parameters", size, limit)
        return grid_points({p.field: p.values or [] for p in request.parameters})
    size = request.samples or 0
    if size > limit:
        raise _too_large("samples", size, limit)
    return monte_carlo_points(_ranges(request), integer, size, request.seed)


def _too_large(field: str, size: int, limit: int) -> InvalidFields:
    return InvalidFields([((field,), f"the sweep would run {size} jobs; the limit is {limit}")], "sweep_error")
