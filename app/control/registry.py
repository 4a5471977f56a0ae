"""Controllers by name: every one is built from a run config, a vehicle model and the reference."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig
from app.control.compound import PMPCFTTSMC
from app.control.mpc_smc import MPCSMC
from app.control.nmpc import NMPC
from app.sim.model import VehicleModel
from app.sim.runner import Controller

ControllerFactory = Callable[[RunConfig, VehicleModel, NDArray[np.float64]], Controller]

CONTROLLERS: dict[str, ControllerFactory] = {
    PMPCFTTSMC.name: PMPCFTTSMC,
    MPCSMC.name: MPCSMC,
    NMPC.name: NMPC,
}


def build_controller(cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> Controller:
    try:
        factory = CONTROLLERS[cfg.controller]
    except KeyError:
        raise ValueError(
            f"controller {cfg.controller!r} is not available; choose one of {sorted(CONTROLLERS)}"
        ) from None
    return factory(cfg, model, reference)
