"""One run from one config: build the plant and the controller, close the loop, measure."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.config.schema import RunConfig
from app.control.registry import build_controller
from app.sim.disturbance import disturbance_series
from app.sim.metrics import compute_metrics
from app.sim.model import VehicleModel
from app.sim.params import VEHICLES
from app.sim.phases import phase_series
from app.sim.plant import Plant
from app.sim.runner import Callback, Event, RunLog, run_closed_loop
from app.sim.trajectory import desired_positions
from app.version import code_version


@dataclass
class RunResult:
    config: RunConfig
    log: RunLog
    metrics: dict[str, Any]
    events: list[Event]
    status: str  # "succeeded", "failed" or "cancelled"
    reason: str
    version: str


def simulate(cfg: RunConfig, callback: Callback | None = None, callback_every: int = 10) -> RunResult:
    """Run ``cfg`` to the end (or until the callback stops it); never raises for a bad run."""
    build_start = time.perf_counter()
    steps = cfg.steps
    horizon = cfg.pmpc.Np
    t_all = np.arange(steps + horizon + 1) * cfg.T
    reference = desired_positions(cfg.trajectory, t_all)  # p_d at every sample and a horizon beyond
    t = t_all[:steps]
    log = RunLog(
        t=t,
        p_d=reference[:steps],
        tau_d=disturbance_series(cfg.disturbance, t),
        phase=phase_series(steps, cfg.allocator.k_T1, cfg.allocator.k_T2),
    )
    model = VehicleModel(VEHICLES[cfg.vehicle.params])
    x0 = np.concatenate([cfg.initial.eta0, cfg.initial.nu0])
    plant = Plant(model, cfg.T, cfg.vehicle.substeps, x0)
    controller = build_controller(cfg, model, reference)
    build_time = time.perf_counter() - build_start
    outcome = run_closed_loop(controller, plant, log, callback=callback, callback_every=callback_every)
    log = outcome.log if outcome.log.n == steps else outcome.log.truncated()
    metrics = compute_metrics(log, cfg, outcome.events)
    metrics.update(
        {
            "status": outcome.status,
            "build_time_s": build_time,
            "wall_time_s": outcome.wall_time_s,
            "real_time_factor": (log.n * cfg.T) / outcome.wall_time_s if outcome.wall_time_s > 0 else None,
        }
    )
    return RunResult(cfg, log, metrics, outcome.events, outcome.status, outcome.reason, code_version())
