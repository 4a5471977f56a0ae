"""Measures of a docking study (a Monte Carlo over many runs): the success rate with its Wilson
score interval, the percentile envelope of the position error over time, and where each run
crossed the station's entry plane. Pure functions of what each run contributes (a
:class:`~app.messages.StudyPoint`, computed once per run by :func:`study_point`)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.messages import StudyPoint
from app.sim.dock import Station, station
from app.sim.metrics import position_error
from app.simulate import RunResult

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile: a two-sided 95 % interval
TRACE_POINTS = 200  # error samples a run contributes, evenly spread over its duration
ENVELOPE_POINTS = 200  # times of the study's envelope
PERCENTILES = (5.0, 50.0, 95.0)
JUDGED = ("succeeded", "failed")  # a run that ended with measures counts: one that diverged did not dock


def judged(status: str, metrics: Mapping[str, Any] | None) -> bool:
    """Whether a run counts in a study: it ended with measures (not cancelled, not lost before measuring)."""
    return status in JUDGED and metrics is not None


def wilson_interval(successes: int, runs: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (E. B. Wilson, "Probable inference, the law
    of succession, and statistical inference", JASA 22, 1927): the ``p`` with
    ``|successes/runs - p| <= z sqrt(p (1 - p) / runs)``. Unlike the normal approximation it stays
    inside [0, 1] and is not empty at 0 or ``runs`` successes."""
    if runs <= 0 or not 0 <= successes <= runs:
        raise ValueError(f"need 0 <= successes <= runs and runs > 0, got {successes} of {runs}")
    p, z2 = successes / runs, z * z
    centre = (p + z2 / (2 * runs)) / (1 + z2 / runs)
    half = z / (1 + z2 / runs) * math.sqrt(p * (1 - p) / runs + z2 / (4 * runs * runs))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Success:
    """How many runs docked, of those with a verdict, and the 95 % Wilson interval of the rate."""

    runs: int
    docked: int
    rate: float
    low: float
    high: float


def success(verdicts: Sequence[bool | None]) -> Success | None:
    """The success rate over the runs with a verdict (None entries: no station, or no run); None
    when no run has one."""
    judged = [v for v in verdicts if v is not None]
    if not judged:
        return None
    docked = sum(judged)
    low, high = wilson_interval(docked, len(judged))
    return Success(len(judged), docked, docked / len(judged), low, high)


def sensitivity(verdicts: Sequence[bool | None], perturbed: Sequence[bool | None]) -> list[bool | None]:
    """Whether each run's verdict flips when the run is repeated with its start perturbed
    (``perturbed``: the repetitions' verdicts, in the same order): None for a run without a verdict
    (nothing to flip); a repetition without one (it diverged, or ended early) counts as a flip."""
    return [None if v is None else p != v for v, p in zip(verdicts, perturbed, strict=True)]


def plane_axes(s: Station) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit axes of the entry plane (NED): ``right`` of a vehicle approaching along the axis
    (horizontal), and ``down`` (completing ``axis, right, down`` as a right-handed frame, like the
    body's x, y, z). A vertical axis takes north as its right."""
    horizontal = np.cross(np.array([0.0, 0.0, 1.0]), s.axis)
    norm = float(np.linalg.norm(horizontal))
    right = horizontal / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    return right, np.cross(s.axis, right)


def plane_offset(s: Station, crossing: Sequence[float]) -> list[float]:
    """``[right, down]`` (m): where ``crossing`` (3,) lies in the entry plane, from the station's axis."""
    offset = np.asarray(crossing, dtype=float) - s.position
    right, down = plane_axes(s)
    return [float(offset @ right), float(offset @ down)]


def _rounded(values: NDArray[np.float64]) -> list[float | None]:
    """4 significant digits (what a percentile chart can show), NaN as null."""
    return [float(f"{v:.4g}") if math.isfinite(v) else None for v in values.tolist()]


def study_point(result: RunResult) -> StudyPoint:
    """What ``result`` adds to a study: its position error at :data:`TRACE_POINTS` times evenly
    spread over the run, its verdict and where it crossed the entry plane."""
    log, cfg = result.log, result.config
    t = log.t[: log.n]
    grid = np.linspace(0.0, float(t[-1]), min(log.n, TRACE_POINTS)) if log.n else np.zeros(0)
    error = np.interp(grid, t, position_error(log)) if log.n else np.zeros(0)
    s, crossing = station(cfg), result.metrics.get("dock_crossing")
    return {
        "t_end": float(t[-1]) if log.n else 0.0,
        "error": _rounded(error),
        "offset": plane_offset(s, crossing) if s is not None and crossing is not None else None,
        "docked": result.metrics.get("docked"),
        "funnel_radius": cfg.dock.funnel_radius,
    }


@dataclass(frozen=True)
class Envelope:
    """Percentiles of the position error across runs at common times: ``t`` (K,) s; ``p5``, ``p50``,
    ``p95`` (K,) m (NaN where no run covers ``t``); ``runs`` (K,) how many runs each time covers."""

    t: NDArray[np.float64]
    p5: NDArray[np.float64]
    p50: NDArray[np.float64]
    p95: NDArray[np.float64]
    runs: NDArray[np.int64]


Trace = tuple[float, NDArray[np.float64]]  # a run's t_end (s) and its error (m) at times evenly spread over [0, t_end]


def trace_of(point: StudyPoint) -> Trace | None:
    """The error trace of a run's study point (None: too short to have one)."""
    if len(point["error"]) < 2:
        return None
    return point["t_end"], np.array([np.nan if v is None else v for v in point["error"]], dtype=float)


def envelope(traces: Sequence[Trace], size: int = ENVELOPE_POINTS) -> Envelope | None:
    """The p5, p50 and p95 of the runs' error at common times: their own when they share them, else
    ``size`` times over [0, longest run], each run interpolated linearly between its own samples and
    counted only within its duration (a run that failed early stops counting where it stopped);
    None without traces."""
    if not traces:
        return None
    shapes = {(t_end, error.size) for t_end, error in traces}
    if len(shapes) == 1:  # every run on the same times (a study that varies no duration): no interpolation
        ((t_end, count),) = shapes
        grid, values = np.linspace(0.0, t_end, count), np.vstack([error for _, error in traces])
    else:
        grid = np.linspace(0.0, max(t_end for t_end, _ in traces), size)
        values = np.full((len(traces), size), np.nan)
        for row, (t_end, error) in zip(values, traces):
            inside = grid <= t_end * (1 + 1e-12)
            row[inside] = np.interp(grid[inside], np.linspace(0.0, t_end, error.size), error)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # "All-NaN slice": a time no run covers, NaN
        p5, p50, p95 = np.nanpercentile(values, PERCENTILES, axis=0)
    return Envelope(grid, p5, p50, p95, np.isfinite(values).sum(axis=0).astype(np.int64))


def common_funnel_radius(radii: Iterable[float]) -> float | None:
    """The funnel radius every run shares (m); None when they differ (a study that varies it) or none ran."""
    distinct = set(radii)
    return distinct.pop() if len(distinct) == 1 else None
