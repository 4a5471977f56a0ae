"""The points of a sweep or a study: a grid (every combination) or a seeded Monte Carlo over numeric
config fields, and the overrides that set a point. Shared by the service (``POST /api/sweeps``) and
``uuv study``, so that the same request and seed give the same points either way."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.config.loader import ConfigError, config_to_dict, lookup, split_index
from app.config.schema import RunConfig

Point = dict[str, float]  # swept field to its value (an integer field's value is an int)
INTEGER_LIMIT = 2.0**62  # what numpy draws integers from (int64), with room


@dataclass(frozen=True)
class Range:
    """Monte Carlo: a field drawn uniformly from ``[low, high]`` (an integer field from its integers)."""

    field: str
    low: float
    high: float


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def field_kinds(base: RunConfig, fields: Sequence[str]) -> dict[str, bool]:
    """For each field, whether it is an integer field (``navigation.seed``); :class:`ConfigError`
    naming every field that is unknown or not numeric. A whole vector field
    (``disturbance.amplitude``) takes one value for every entry, an entry (``disturbance.phases[2]``)
    its own."""
    data = config_to_dict(base)
    kinds: dict[str, bool] = {}
    errors: list[tuple[str, str]] = []
    for field in fields:
        try:
            value = lookup(data, field)
        except KeyError:
            errors.append((field, f"unknown config field {field!r}"))
            continue
        if not _numeric(value) and not (isinstance(value, list) and value and all(map(_numeric, value))):
            errors.append((field, f"{field!r} is not a numeric field (it holds {value!r})"))
            continue
        kinds[field] = isinstance(value, int) and not isinstance(value, bool)
    if errors:
        raise ConfigError(errors)
    return kinds


def check_ranges(ranges: Sequence[Range], integer: Mapping[str, bool]) -> None:
    """:class:`ConfigError` naming each range with ``low > high``, one too wide to draw from, or an
    integer field's range beyond int64 or that holds no integer."""
    errors = []
    for r in ranges:
        if r.low > r.high:
            errors.append((r.field, f"low {r.low:g} is above high {r.high:g}"))
        elif not math.isfinite(r.high - r.low):
            errors.append(
                (r.field, f"[{r.low:g}, {r.high:g}] is too wide to draw from (its width is not a finite number)")
            )
        elif integer[r.field] and max(abs(r.low), abs(r.high)) > INTEGER_LIMIT:
            errors.append((r.field, f"an integer field's range must lie within +-{INTEGER_LIMIT:g}"))
        elif integer[r.field] and math.ceil(r.low) > math.floor(r.high):
            errors.append((r.field, f"{r.field!r} is an integer field: [{r.low:g}, {r.high:g}] holds no integer"))
    if errors:
        raise ConfigError(errors)


def grid_points(grid: Mapping[str, Sequence[float]]) -> list[Point]:
    """Every combination of the fields' values, the last field varying fastest."""
    fields = list(grid)
    return [dict(zip(fields, combo)) for combo in itertools.product(*grid.values())]


def monte_carlo_points(ranges: Sequence[Range], integer: Mapping[str, bool], samples: int, seed: int) -> list[Point]:
    """``samples`` points drawn from ``numpy.random.default_rng(seed)``, one field after the other:
    uniform in ``[low, high]``, or uniform over the integers in it for an integer field."""
    rng = np.random.default_rng(seed)
    columns: list[list[Any]] = []
    for r in ranges:
        if integer[r.field]:
            columns.append(rng.integers(math.ceil(r.low), math.floor(r.high), size=samples, endpoint=True).tolist())
        else:
            columns.append(rng.uniform(r.low, r.high, size=samples).tolist())
    return [dict(zip((r.field for r in ranges), values)) for values in zip(*columns)]


def point_overrides(base: RunConfig, point: Mapping[str, float], integer: Mapping[str, bool]) -> dict[str, Any]:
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
