"""PMPC-FTTSMC (Algorithm 1): the paper's compound controller.

Kinematics loop: the PMPC gives the velocity increment ``O_p(k)``; dynamics loop: the FTTSMC with
the RBF observer tracks ``nu_r(k) = nu(k-1) + O_p(k)``, ``nu_r_dot(k) = O_p(k) / T`` (Eq. 37). The
sample is composed once (app.control.algorithm1.pmpc_fttsmc_sample) and evaluated step by step
(app.control.staged) or as native batches (app.control.fused).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig
from app.control.algorithm1 import pmpc_fttsmc_sample
from app.control.allocator import WeightAllocator, allocator_step
from app.control.composition import Block, OnNumbers, Sample
from app.control.fttsmc import FTTSMC, fttsmc_step
from app.control.observer import RBFObserver, observer_step
from app.control.pmpc import PMPC, kinematic_pieces
from app.control.subproblems import PMPC_CHAIN
from app.messages import Event
from app.sim.model import VehicleModel
from app.sim.params import VEHICLES


class PMPCFTTSMC:
    """The paper's controller: the PMPC's sub-problems (:data:`PMPC_CHAIN`), the FTTSMC (Eq. 41) and
    the RBF observer (Eqs. 32-34) or none, composed by app.control.algorithm1.pmpc_fttsmc_sample."""

    name = "pmpc-fttsmc"
    chain = PMPC_CHAIN

    def __init__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> None:
        """``reference`` holds ``p_d`` at every sample of the run and ``Np`` beyond, (steps + Np + 1, 3)."""
        self.events: list[Event] = []
        self.T, self.Np = cfg.T, cfg.pmpc.Np
        self.reference = reference
        self.pmpc = PMPC(cfg)
        self.fttsmc = FTTSMC(model, cfg.T, cfg.fttsmc)
        nu0 = np.asarray(cfg.initial.nu0, dtype=float)
        self.observer = (
            RBFObserver(model, cfg.T, cfg.vehicle.substeps, cfg.observer, nu0) if cfg.observer.kind != "none" else None
        )
        self.mpcs = self.pmpc.mpcs
        self.allocator = WeightAllocator(cfg)
        self.blocks: dict[str, Block | OnNumbers] = {"allocator": self.allocator, "fttsmc": self.fttsmc}
        if self.observer is not None:
            self.blocks["observer"] = self.observer
        self.nu_prev = nu0.copy()  # nu(k-1)
        self.tau_prev = np.zeros(6)  # tau(k-1) as applied

    @staticmethod
    def pieces(cfg: RunConfig) -> list[Callable[[], object]]:
        """The builders of its native libraries, slowest first (app.prepare)."""
        params = VEHICLES[cfg.vehicle.params]
        tasks: list[Callable[[], object]] = []
        if cfg.observer.kind != "none":
            tasks.append(partial(observer_step, params, cfg.T, cfg.observer.neurons, cfg.vehicle.substeps))
        return [*tasks, *kinematic_pieces(cfg), partial(fttsmc_step, params, cfg.T), allocator_step]

    @property
    def sample(self) -> Sample:
        return pmpc_fttsmc_sample

    def carried(self) -> dict[str, NDArray[np.float64]]:
        state = {"nu_prev": self.nu_prev, "tau_prev": self.tau_prev, **self.allocator.state}
        if self.observer is not None:
            state.update(self.observer.state)
        state.update(self.fttsmc.state)
        state.update(self.chain.carried(self.mpcs))
        return state

    def before(self, k: int) -> None:
        """Nothing: the PMPC's bounds change only by a live edit."""

    def update(self, cfg: RunConfig) -> None:
        """Apply the live-editable fields of ``cfg`` (app.config.live) from the next sample on."""
        self.pmpc.configure(cfg)
        self.allocator.configure(cfg)
        self.fttsmc.set_gains(cfg.fttsmc)
        if self.observer:
            self.observer.set_gains(cfg.observer)
