"""Controllers by name: every one is built from a run config, a vehicle model and the reference, and
composes its sample of Algorithm 1 (app.control.algorithm1)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig
from app.control import composition, nmpc
from app.control.composition import Composed
from app.control.compound import PMPCFTTSMC
from app.control.mpc_smc import MPCSMC
from app.control.nmpc import NMPC
from app.control.subproblems import Chain
from app.sim.dock import station
from app.sim.model import VehicleModel, current_velocity
from app.sim.navigation import Navigation


class ControllerClass(Protocol):
    """A controller's class: built from the run config, the vehicle model and the reference; it
    declares its sub-problems and the builders of its native libraries (app.prepare)."""

    chain: Chain

    def __call__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> Composed: ...

    def pieces(self, cfg: RunConfig) -> list[Callable[[], object]]: ...


CONTROLLERS: dict[str, ControllerClass] = {
    PMPCFTTSMC.name: PMPCFTTSMC,
    MPCSMC.name: MPCSMC,
    NMPC.name: NMPC,
}


def controller_events() -> dict[str, str]:
    """What each event a controller's run records means, in words, by kind (``GET /api/health``)."""
    rows = {row.event: row.meaning for controller in CONTROLLERS.values() for row in controller.chain}
    return {**rows, **nmpc.EVENTS, **composition.EVENTS}


def build_controller(cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> Composed:
    """``cfg.controller`` built for ``model`` and ``reference``, seeing the acoustic navigation's pose
    where ``navigation.kind`` says so."""
    try:
        factory = CONTROLLERS[cfg.controller]
    except KeyError:
        raise ValueError(
            f"controller {cfg.controller!r} is not available; choose one of {sorted(CONTROLLERS)}"
        ) from None
    controller = factory(cfg, model, reference)
    if cfg.navigation.kind == "acoustic":  # the pose it sees: the acoustic navigation's estimate
        docking = station(cfg)  # the USBL transceiver sits at the docking station (the path's end if none)
        beacon = docking.position if docking is not None else np.asarray(reference[-1], dtype=float)
        controller.blocks["navigation"] = Navigation(
            cfg.navigation,
            beacon,
            cfg.T,
            cfg.steps,
            np.asarray(cfg.initial.pose, dtype=float),
            current_velocity(cfg.current.speed, cfg.current.heading),  # what its water track measures: the truth
            heading_water=cfg.pmpc.heading_reference == "water",
        )
    return controller
