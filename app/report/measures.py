"""The measures a table of runs shows, by dotted name, and their values in a run's metrics tree
(app.report.writer.result_summary): one declaration for the service's tables and ``uuv study``."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.config.loader import lookup

HEADLINE_METRICS = (
    "docked",
    "dock_miss_m",
    "dock_heading_error_rad",
    "dock_pitch_error_rad",
    "dock_speed_mps",
    "settling_time_s",
    "rms_error_after_settling_m",
    "max_error_after_settling_m",
    "final_error_m",
    "iterations.H.mean",
    "iterations.S.mean",
    "solve_time_ms.H.mean",
    "solve_time_ms.S.mean",
    "phases.docking.max_roll_excess_rad",
    "phases.docking.max_pitch_excess_rad",
    "transition_duration_s",
    "infeasible_events",
    "control_effort_Ns",
    "chattering_N",
    *(f"smoothness.{name}" for name in ("high_band_rms_N", "variation_by_phase_N.search[0]", "variation_N[0]")),
    *(f"saturation_fraction[{axis}]" for axis in range(6)),  # commands beyond vehicle.tau_max, per axis
    "wall_time_s",
)


def measure_values(metrics: Mapping[str, Any], names: Sequence[str]) -> dict[str, float | None]:
    """The numeric value of each of ``names`` (dotted, a list entry as ``name[i]``) in a metrics
    tree; None where it is missing, not a number or not finite. A verdict counts as 1 or 0, so that
    its mean over runs is a success rate."""
    values: dict[str, float | None] = {}
    for name in names:
        try:
            value = lookup(metrics, name)
        except KeyError:
            value = None
        ok = isinstance(value, (int, float)) and math.isfinite(value)
        values[name] = float(value) if ok else None
    return values


@dataclass(frozen=True)
class Spread:
    """Count, mean, population standard deviation, least and greatest of a measure over runs."""

    count: int
    mean: float | None
    std: float | None
    min: float | None
    max: float | None


def spread_of(values: Iterable[float | None]) -> Spread:
    """:class:`Spread` of the values that are not None (all None fields when there are none)."""
    known = np.array([v for v in values if v is not None], dtype=float)
    if not known.size:
        return Spread(0, None, None, None, None)
    return Spread(known.size, float(known.mean()), float(known.std()), float(known.min()), float(known.max()))
