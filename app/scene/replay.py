"""Replays of finished jobs, from their stored time series: one :class:`Track` per job, and the
alignment of several tracks (one per controller of a comparison) on one time base. numpy only."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

ETA = ("x", "y", "z", "phi", "theta", "psi")


@dataclass(frozen=True)
class Track:
    """One job's stored run: times (N,), poses ``eta`` (N, 6), overall error (N,) and phase (N,); the
    navigation's estimate of the positions (N, 3) for an acoustic run, else None."""

    label: str
    job_id: str
    t: NDArray[np.float64]
    eta: NDArray[np.float64]
    error: NDArray[np.float64]
    phase: NDArray[np.float64]
    estimate: NDArray[np.float64] | None = None

    @property
    def end(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def index_at(self, t: float) -> int:
        """The last sample at or before ``t`` (the first before the track starts, the last after it ends)."""
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        return min(max(k, 0), len(self.t) - 1)

    def eta_at(self, t: float) -> NDArray[np.float64]:
        """The pose (6,) shown at replay time ``t``: a vehicle whose run ended early stays where it stopped."""
        return self.eta[self.index_at(t)]

    def path_until(self, t: float) -> NDArray[np.float64]:
        """The positions (k + 1, 3) travelled up to replay time ``t``."""
        return self.eta[: self.index_at(t) + 1, :3]

    def estimate_until(self, t: float) -> NDArray[np.float64] | None:
        """The navigation's estimate of :meth:`path_until` (k + 1, 3); None for a run without one."""
        return None if self.estimate is None else self.estimate[: self.index_at(t) + 1]


def _column(data: dict[str, list[Any]], name: str) -> NDArray[np.float64]:
    return np.asarray([math.nan if v is None else v for v in data[name]], dtype=np.float64)


def track_from_series(label: str, job_id: str, data: dict[str, list[Any]]) -> Track:
    """A track from the columns of a job's timeseries (GET /api/jobs/{id}/timeseries?format=json)."""
    eta = np.column_stack([_column(data, n) for n in ETA]) if data["t"] else np.zeros((0, 6))
    p_d = np.column_stack([_column(data, n) for n in ("x_d", "y_d", "z_d")]) if data["t"] else np.zeros((0, 3))
    keep = np.all(np.isfinite(eta), axis=1)  # a diverged sample has no pose to show
    names = ("eta_hat_1", "eta_hat_2", "eta_hat_3")
    estimate = np.column_stack([_column(data, n) for n in names]) if names[0] in data and data["t"] else None
    if estimate is not None and np.array_equal(estimate, eta[:, :3], equal_nan=True):
        estimate = None  # perfect navigation: the controller saw the truth, nothing to draw beside it
    return Track(
        label=label,
        job_id=job_id,
        t=_column(data, "t")[keep],
        eta=eta[keep],
        error=np.linalg.norm(eta[keep, :3] - p_d[keep], axis=1),
        phase=_column(data, "phase")[keep],
        estimate=None if estimate is None else estimate[keep],
    )


def time_base(tracks: Sequence[Track], most: int) -> NDArray[np.float64]:
    """One time base (M,) for all ``tracks``: the union of their sample times, at most ``most`` of them."""
    times = np.unique(np.concatenate([track.t for track in tracks])) if tracks else np.zeros(0)
    if len(times) > most:
        times = times[np.unique(np.linspace(0, len(times) - 1, most).round().astype(int))]
    return times


def aligned(track: Track, times: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``values`` (N,) of ``track`` on ``times`` (M,): the last sample at or before each time, NaN
    outside the track (before it starts, after it ends), so an early end shows as a line that stops."""
    k = np.searchsorted(track.t, times, side="right") - 1
    inside = (k >= 0) & (times <= track.end)
    out = np.full(len(times), np.nan)
    out[inside] = values[k[inside]]
    return out
