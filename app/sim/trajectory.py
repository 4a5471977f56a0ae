"""Desired trajectories p_d(t): the spiral of Eq. 55 and the search-and-docking path of Eqs. 56-57."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig, TrajectoryConfig

LITERAL_DOCK_X = 14.0  # docking-line x of Eq. 57 as printed (m)


def desired_positions(cfg: TrajectoryConfig, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``p_d(t)`` for each time in ``t``, (N, 3), in metres (z up: the vehicle dives as z < 0)."""
    A, w = cfg.amplitude, cfg.angular_rate
    if cfg.kind == "spiral":  # Eq. 55
        return np.column_stack([A * np.sin(w * t), A * np.cos(w * t) - A, -cfg.descent_rate * t])
    # Eq. 56 until t_dock, then the docking line of Eq. 57
    t_hold = np.minimum(t, cfg.t_dock)
    x_search = A * np.exp(-cfg.decay * t_hold) * np.sin(w * t_hold)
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
