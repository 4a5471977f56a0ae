"""The points of a sweep: a grid (every combination) or a seeded Monte Carlo over numeric fields."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from app.api.exceptions import InvalidFields
from app.api.schemas import SweepCreate
from app.config.loader import config_to_dict, lookup, split_index
from app.config.schema import RunConfig


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_fields(request: SweepCreate, base: RunConfig) -> dict[str, bool]:
    """For each swept field, whether it is an integer field; :class:`InvalidFields` if one is not numeric.

    A whole vector field (``disturbance.amplitude``) takes one value for every entry."""
    data = config_to_dict(base)
    kinds: dict[str, bool] = {}
    errors: list[tuple[tuple[str | int, ...], str]] = []
    for i, p in enumerate(request.parameters):
        try:
            value = lookup(data, p.field)
        except KeyError:
            errors.append((("parameters", i, "field"), f"unknown config field {p.field!r}"))
            continue
        if not _numeric(value) and not (isinstance(value, list) and value and all(map(_numeric, value))):
            errors.append((("parameters", i, "field"), f"{p.field!r} is not a numeric field (it holds {value!r})"))
            continue
        kinds[p.field] = isinstance(value, int) and not isinstance(value, bool)
        if kinds[p.field] and request.mode == "monte_carlo" and math.ceil(p.low or 0) > math.floor(p.high or 0):
            errors.append((("parameters", i), f"{p.field!r} is an integer field: [low, high] holds no integer"))
    if errors:
        raise InvalidFields(errors, "sweep_error")
    return kinds


def sweep_points(request: SweepCreate, integer: dict[str, bool], limit: int) -> list[dict[str, float]]:
    """Every point of the sweep (field to value); :class:`InvalidFields` when there are more than ``limit``."""
    fields = [p.field for p in request.parameters]
    if request.mode == "grid":
        size = math.prod(len(p.values or ()) for p in request.parameters)
        if size > limit:
            raise _too_large("parameters", size, limit)
        grids = [p.values or [] for p in request.parameters]
        return [dict(zip(fields, combo)) for combo in itertools.product(*grids)]
    size = request.samples or 0
    if size > limit:
        raise _too_large("samples", size, limit)
    rng = np.random.default_rng(request.seed)
    columns = []
    for p in request.parameters:
        low, high = float(p.low or 0.0), float(p.high or 0.0)
        if integer[p.field]:
            columns.append(rng.integers(math.ceil(low), math.floor(high), size=size, endpoint=True).tolist())
        else:
            columns.append(rng.uniform(low, high, size=size).tolist())
    return [dict(zip(fields, values)) for values in zip(*columns)]


def _too_large(field: str, size: int, limit: int) -> InvalidFields:
    return InvalidFields([((field,), f"the sweep would run {size} jobs; the limit is {limit}")], "sweep_error")


def point_overrides(base: RunConfig, point: dict[str, float], integer: dict[str, bool]) -> dict[str, Any]:
    """Dotted overrides that set a point's values (a vector entry replaces its whole vector)."""
    data = config_to_dict(base)
    overrides: dict[str, Any] = {}
    for field, value in point.items():
        path, index = split_index(field)
        number: float | int = round(value) if integer[field] else value
        if index is None:
            overrides[field] = number
        else:
            vector = overrides.get(path, lookup(data, path))
            vector = [vector] * len(lookup(data, path)) if _numeric(vector) else list(vector)
            vector[index] = number
            overrides[path] = vector
    return overrides
