"""Desired trajectories p_d(t): the spiral of Eq. 55 and the search-and-docking path of Eqs. 56-57."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig, TrajectoryConfig
from app.sim import libm

LITERAL_DOCK_X = 14.0  # docking-line x of Eq. 57 as printed (m)


def desired_positions(cfg: TrajectoryConfig, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``p_d(t)`` for each time in ``t``, (N, 3), in metres (z up: the vehicle dives as z < 0)."""
    A, w = cfg.amplitude, cfg.angular_rate
    if cfg.kind == "spiral":  # Eq. 55
        return np.column_stack([A * libm.sin(w * t), A * libm.cos(w * t) - A, -cfg.descent_rate * t])
    # Eq. 56 until t_dock, then the docking line of Eq. 57
    t_hold = np.minimum(t, cfg.t_dock)
    x_search = A * libm.exp(-cfg.decay * t_hold) * libm.sin(w * t_hold)
    x_dock = LITERAL_DOCK_X if cfg.kind == "search-dock-literal" else x_search
    docking = t >= cfg.t_dock
    x = np.where(docking, x_dock, x_search)
    z = -cfg.descent_rate * t_hold
    return np.column_stack([x, cfg.forward_speed * t, z])


def run_reference(cfg: RunConfig) -> NDArray[np.float64]:
    """``p_d`` at every sample of the run and a prediction horizon beyond, (steps + Np + 1, 3):
    the MPC at sample k reads rows ``k+1 .. k+Np``."""
    t = np.arange(cfg.steps + cfg.pmpc.Np + 1, dtype=np.float64) * cfg.T
    return desired_positions(cfg.trajectory, t)


def path_attitude(p_d: NDArray[np.float64], T: float) -> NDArray[np.float64]:
    """Pitch and heading of the path tangent at every sample of ``p_d`` (N, 3), as (N, 2) in rad.

    The heading is unwrapped (continuous, like the vehicle's integrated ``psi``); pitch is nose-up
    positive with the paper's ``z_dot = -u sin(theta) + ...`` (Eq. 4), so a dive (z falling) is a
    positive pitch. Where the path stands still the last direction is kept.
    """
    if len(p_d) < 2:
        return np.zeros((len(p_d), 2))
    d = np.gradient(p_d, T, axis=0)
    horizontal = np.hypot(d[:, 0], d[:, 1])
    moving = np.linalg.norm(d, axis=1) > 1e-9
    index = np.maximum.accumulate(np.where(moving, np.arange(len(d)), 0))
    d, horizontal = d[index], horizontal[index]
    return np.column_stack([libm.arctan2(-d[:, 2], horizontal), np.unwrap(libm.arctan2(d[:, 1], d[:, 0]))])
