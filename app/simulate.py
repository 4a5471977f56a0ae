"""One run from one config: build the plant and the controller, close the loop, measure."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray

from app.config.live import classify_changes
from app.config.loader import ConfigError, apply_overrides
from app.config.schema import CurrentConfig, Edit, RunConfig
from app.control.composition import Composed
from app.control.debug import Debug
from app.control.fused import FusedStep
from app.control.registry import build_controller, controller_events
from app.control.staged import Staged
from app.messages import Event, RunStatus
from app.sim.actuators import ACTUATIONS
from app.sim.compiled import casadi_graphs
from app.sim.disturbance import disturbance_series
from app.sim.fresh import run_memory
from app.sim.metrics import compute_metrics
from app.sim.model import VehicleModel, current_effect_series, current_velocity
from app.sim.params import VEHICLES
from app.sim.phases import Phase, transition_start
from app.sim.plant import Plant
from app.sim.runner import Callback, Controller, RunLog, Stepper, run_closed_loop
from app.sim.trajectory import path_attitude, run_reference
from app.version import code_version

# The events of a run's live edits, kind: meaning (the controllers' are app.control.registry.controller_events)
EDIT_EVENTS = {
    "config_updated": "a live edit took effect from here",
    "update_rejected": "a live edit was refused (invalid when it arrived)",
    "update_needs_restart": "a live edit was refused: these fields cannot change mid-run",
}
UpdateSource = Callable[[], Mapping[str, Any] | None]  # polled during a run: dotted overrides, or None


class LiveUpdatable(Protocol):
    """A controller that takes a new config mid-run (applied from its next step)."""

    def update(self, cfg: RunConfig) -> None: ...


@dataclass
class RunResult:
    config: RunConfig  # the run's record: the config it started from and every edit it applied (its schedule)
    in_force: RunConfig  # the config in force at the end (the edits applied, no schedule)
    log: RunLog
    metrics: dict[str, Any]
    events: list[Event]
    status: RunStatus
    reason: str
    version: str


STEP_BY_STEP: dict[str, Callable[[Composed, Plant], Stepper]] = {
    "compiled": Staged,
    "debug": Debug,
}  # solver.evaluation: how a run step by step evaluates a sample


def event_meanings() -> dict[str, str]:
    """What each event of a run means, in words, by kind (``GET /api/health`` serves them to the job page)."""
    return {**controller_events(), **EDIT_EVENTS}


def ocean_current(cfg: CurrentConfig) -> tuple[float, float, float] | None:
    """The current's velocity in NED (m/s), None where there is none (still water, as in the paper)."""
    if cfg.speed == 0:
        return None
    x, y, z = current_velocity(cfg.speed, cfg.heading)
    return float(x), float(y), float(z)


def build_loop(cfg: RunConfig, reference: NDArray[np.float64]) -> tuple[Plant, Composed, Stepper]:
    """The plant at the initial state, the controller, and what advances them: the controller's
    composition of a sample as native batches if ``cfg`` runs them, else sample by sample (compiled
    stages, or the composition itself on numbers: ``solver.evaluation``)."""
    with casadi_graphs():  # a Dask worker builds runs in threads
        model = VehicleModel(VEHICLES[cfg.vehicle.params])
        x0 = np.concatenate([cfg.initial.pose, cfg.initial.nu0])
        vehicle = cfg.vehicle
        actuation = ACTUATIONS.get(vehicle.actuation)  # none: generalized forces
        current = ocean_current(cfg.current)
        plant = Plant(
            model, cfg.T, vehicle.substeps, x0, vehicle.tau_max, current, actuation, vehicle.allocation_weights
        )
        controller = build_controller(cfg, model, reference)
        stepper: Stepper = (
            FusedStep(controller, plant) if cfg.fused else STEP_BY_STEP[cfg.solver.evaluation](controller, plant)
        )
    return plant, controller, stepper


class LiveConfig:
    """Applies edits to a running simulation from the next sample, or records why it cannot; the
    edits applied are the run's schedule (``applied``), which repeats the run when given as
    ``RunConfig.edits``."""

    def __init__(self, cfg: RunConfig, controller: Controller, log: RunLog) -> None:
        self.cfg, self.controller, self.log = cfg, controller, log
        self.events: list[Event] = []
        self.applied: list[Edit] = []

    def apply(self, overrides: Mapping[str, Any]) -> None:
        k = self.log.n  # the next sample to run
        t = float(k * self.cfg.T)
        try:
            new = apply_overrides(self.cfg, overrides)
        except ConfigError as exc:
            self.events.append(Event(k, t, "update_rejected", str(exc)))
            return
        live, restart = classify_changes(self.cfg, new, k, transition_start(self.log.phase[:k]) is not None)
        if not hasattr(self.controller, "update"):  # a controller without live updates takes none
            restart = sorted(live + restart)
        if restart:
            self.events.append(Event(k, t, "update_needs_restart", f"cannot change during a run: {', '.join(restart)}"))
            return
        cast(LiveUpdatable, self.controller).update(new)
        later = slice(k, None)
        self.log.tau_d[later] = disturbance_series(new.disturbance, self.log.t[later])
        self.events.append(Event(k, t, "config_updated", json.dumps(dict(overrides))))
        self.applied.append(Edit(k=k, overrides=dict(overrides)))
        self.cfg = new


def simulate(
    cfg: RunConfig,
    callback: Callback | None = None,
    callback_every: int = 10,
    updates: UpdateSource | None = None,
) -> RunResult:
    """Run ``cfg`` to the end (or until the callback stops it); never raises for a bad run.

    The edits of ``cfg.edits`` apply exactly before their samples. ``updates``, polled as often as
    ``callback``, may return dotted overrides to apply from the next sample (app.config.live says
    which fields can change mid-run; the others are refused with an ``update_needs_restart`` event,
    and the caller decides whether to restart). The result's ``config`` records both as its schedule.
    """
    build_start = time.perf_counter()
    submitted, cfg = cfg, replace(cfg, edits=())
    scheduled = list(submitted.edits)
    steps = cfg.steps
    reference = run_reference(cfg)
    t = np.arange(steps, dtype=np.float64) * cfg.T
    log = RunLog(
        t=t,
        p_d=reference[:steps],
        tau_d=disturbance_series(cfg.disturbance, t),
        phase=np.full(steps, Phase.SEARCH, dtype=np.int8),  # each sample's as it runs (app.control.allocator)
        path_attitude=path_attitude(reference[:steps], cfg.T),
    )
    if (actuation := ACTUATIONS.get(cfg.vehicle.actuation)) is not None:
        log.actuators = actuation.names
    with run_memory():  # the run's own solvers: nothing a run before it left in them (app.sim.fresh)
        plant, controller, stepper = build_loop(cfg, reference)
    build_time = time.perf_counter() - build_start
    live = LiveConfig(cfg, controller, log)

    def watch(current: RunLog) -> bool:
        if callback is not None and not callback(current):
            return False  # stopping: an edit that came with the cancel never runs, so it is not applied
        while scheduled and scheduled[0].k == current.n:
            live.apply(scheduled.pop(0).overrides)
        if updates is not None and (overrides := updates()):
            live.apply(overrides)
        return True

    polled = callback is not None or updates is not None
    outcome = run_closed_loop(
        controller,
        plant,
        log,
        callback=watch if polled or scheduled else None,
        callback_every=callback_every if polled else None,
        stops=[edit.k for edit in scheduled],
        stepper=stepper,
    )
    log = outcome.log if outcome.log.n == steps else outcome.log.truncated()
    if (v_c := ocean_current(cfg.current)) is not None:  # the current's share of the lumped disturbance
        log.tau_c[: log.n] = current_effect_series(VEHICLES[cfg.vehicle.params], log.x[: log.n], np.asarray(v_c))
    if cfg.navigation.kind == "perfect":  # the controller knew the current: its estimate is the truth
        log.v_c_hat[: log.n] = current_velocity(cfg.current.speed, cfg.current.heading)
    cfg = live.cfg
    events = sorted(outcome.events + live.events, key=lambda e: e.k)
    metrics = compute_metrics(log, cfg, events)
    metrics.update(
        {
            "status": outcome.status,
            "build_time_s": build_time,
            "wall_time_s": outcome.wall_time_s,
            "real_time_factor": (log.n * cfg.T) / outcome.wall_time_s if outcome.wall_time_s > 0 else None,
        }
    )
    record = replace(submitted, edits=(*live.applied, *scheduled))  # those not reached (a cancelled run) kept
    return RunResult(record, cfg, log, metrics, events, outcome.status, outcome.reason, code_version())
