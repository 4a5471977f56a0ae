"""The docking station and the verdict of a run (SPEC section 4c): did the vehicle dock?

The station sits on the docking line, ``dock.overrun`` before its end (the reference at the end of
the run), its axis along the line; its entry plane is normal to the axis through the station. The
verdict is taken at the first crossing of that plane: the lateral miss from the axis, the heading
and pitch of the nose (body x, Eq. 3) off the axis and the speed, each against its tolerance. A run
that never crosses the plane has not docked. Only search-dock runs that reach the docking line end at a station.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.config.schema import DockConfig, RunConfig
from app.sim.trajectory import desired_positions

NEVER = "never reached the entry plane"


@dataclass(frozen=True)
class Station:
    """Where the station is: its entry plane's centre (3,) and the unit axis of approach (3,)."""

    position: NDArray[np.float64]
    axis: NDArray[np.float64]

    @property
    def attitude(self) -> tuple[float, float]:
        """``(theta, psi)`` of a nose along the axis (``J1 e_x = axis``, Eq. 3; a dive is a positive pitch)."""
        a = self.axis
        return float(-math.asin(max(-1.0, min(1.0, a[2])))), float(math.atan2(a[1], a[0]))


def station(cfg: RunConfig) -> Station | None:
    """The docking station of ``cfg``; None when its run ends on no docking line (the spiral, or a run
    that ends before the line starts at ``trajectory.t_dock``)."""
    t_end = cfg.steps * cfg.T
    if cfg.trajectory.kind == "spiral" or t_end <= cfg.trajectory.t_dock:
        return None
    ends = desired_positions(cfg.trajectory, np.array([max(t_end - cfg.T, 0.0), t_end]))
    step = ends[1] - ends[0]
    length = math.hypot(*step)
    axis = step / length if length > 1e-12 else np.array([0.0, 1.0, 0.0])
    return Station(ends[1] - cfg.dock.overrun * axis, axis)


def axial_lateral(s: Station, positions: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed distance past the entry plane along the axis and lateral distance from the axis (m) of
    each of ``positions`` (N, 3)."""
    offset = positions - s.position
    axial = (offset * s.axis).sum(axis=1)  # products and sums: a BLAS kernel's order depends on the CPU
    lateral = np.linalg.norm(offset - axial[:, None] * s.axis, axis=1)
    return axial, lateral


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def verdict(s: Station, t: NDArray[np.float64], x: NDArray[np.float64], tolerances: DockConfig) -> dict[str, Any]:
    """The docking measures of the states ``x`` (N, 12) at times ``t`` (N,) against ``s``: at the
    first crossing of the entry plane (linearly interpolated between the samples either side), the
    time, the lateral miss, the heading and pitch errors off the axis, the speed ``|nu[:3]|``, and
    whether each is within ``tolerances``; ``dock_reason`` names every one that is not."""
    axial, _ = axial_lateral(s, x[:, :3])
    before = axial < 0
    crossings = np.flatnonzero(before[:-1] & ~before[1:])
    if not crossings.size:
        return {
            "docked": False,
            "dock_time_s": None,
            "dock_miss_m": None,
            "dock_heading_error_rad": None,
            "dock_pitch_error_rad": None,
            "dock_speed_mps": None,
            "dock_reason": NEVER,
            "dock_crossing": None,
        }
    k = int(crossings[0])
    f = float(-axial[k] / (axial[k + 1] - axial[k]))
    at = x[k] + f * (x[k + 1] - x[k])
    _, lateral = axial_lateral(s, at[None, :3])
    theta_axis, psi_axis = s.attitude
    measures = {
        "miss": float(lateral[0]),
        "heading": abs(_wrap(float(at[5]) - psi_axis)),
        "pitch": abs(float(at[4]) - theta_axis),
        "speed": math.hypot(*at[6:9]),
    }
    limits = {
        "miss": ("lateral miss", tolerances.funnel_radius, "m", "funnel radius"),
        "heading": ("heading error", tolerances.max_heading_error, "rad", "max_heading_error"),
        "pitch": ("pitch error", tolerances.max_pitch_error, "rad", "max_pitch_error"),
        "speed": ("speed", tolerances.max_speed, "m/s", "max_speed"),
    }
    failed = [
        f"{what} {measures[name]:.3g} {unit} > {label} {limit:.3g} {unit}"
        for name, (what, limit, unit, label) in limits.items()
        if limit is not None and measures[name] > limit
    ]
    return {
        "docked": not failed,
        "dock_time_s": float(t[k] + f * (t[k + 1] - t[k])),
        "dock_miss_m": measures["miss"],
        "dock_heading_error_rad": measures["heading"],
        "dock_pitch_error_rad": measures["pitch"],
        "dock_speed_mps": measures["speed"],
        "dock_reason": "; ".join(failed) or None,
        "dock_crossing": [float(v) for v in at[:3]],
    }


def docking_measures(t: NDArray[np.float64], x: NDArray[np.float64], cfg: RunConfig) -> dict[str, Any]:
    """:func:`verdict` of a run of ``cfg`` (states ``x`` (N, 12) at ``t``); all None without a station."""
    s = station(cfg)
    if s is None:
        return dict.fromkeys(DOCK_MEASURES)
    return verdict(s, t, x, cfg.dock)


DOCK_MEASURES = (
    "docked",
    "dock_time_s",
    "dock_miss_m",
    "dock_heading_error_rad",
    "dock_pitch_error_rad",
    "dock_speed_mps",
    "dock_reason",
    "dock_crossing",  # where the vehicle crossed the entry plane [x, y, z] (m)
)
