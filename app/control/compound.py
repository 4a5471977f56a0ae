"""PMPC-FTTSMC (Algorithm 1): the paper's compound controller.

Kinematics loop: the PMPC gives the velocity increment ``O_p(k)``; dynamics loop: the FTTSMC with
the RBF observer tracks ``nu_r(k) = nu(k-1) + O_p(k)``, ``nu_r_dot(k) = O_p(k) / T`` (Eq. 37).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig
from app.control.fttsmc import FTTSMC
from app.control.observer import RBFObserver
from app.control.pmpc import PMPC
from app.sim.model import VehicleModel
from app.sim.plant import saturate
from app.sim.runner import Event, StepInfo


class PMPCFTTSMC:
    name = "pmpc-fttsmc"

    def __init__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> None:
        """``reference`` holds ``p_d`` at every sample of the run and ``Np`` beyond, (steps + Np + 1, 3)."""
        self.events: list[Event] = []
        self.T, self.Np = cfg.T, cfg.pmpc.Np
        self.reference = reference
        self.pmpc = PMPC(cfg, self.events)
        self.fttsmc = FTTSMC(model, cfg.T, cfg.fttsmc)
        nu0 = np.asarray(cfg.initial.nu0, dtype=float)
        self.observer = (
            RBFObserver(model, cfg.T, cfg.vehicle.substeps, cfg.observer, nu0) if cfg.observer.kind != "none" else None
        )
        self.nu_prev = nu0.copy()  # nu(k-1)
        self.tau_prev = np.zeros(6)  # tau(k-1) as applied
        self._tau_max = None if cfg.vehicle.tau_max is None else np.asarray(cfg.vehicle.tau_max)
        self._no_estimate = np.zeros(6)

    def update(self, cfg: RunConfig) -> None:
        """Apply the live-editable fields of ``cfg`` (app.config.live) from the next sample on."""
        self.pmpc.configure(cfg)
        self.fttsmc.set_gains(cfg.fttsmc)
        if self.observer:
            self.observer.set_gains(cfg.observer)

    def step(self, k: int, x: NDArray[np.float64]) -> StepInfo:
        eta, nu = x[:6], x[6:]
        out = self.pmpc.step(k, eta, self.nu_prev, self.reference[k + 1 : k + 1 + self.Np])
        nu_r = self.nu_prev + out.O_p
        tau_d_hat = self.observer.step(nu, self.tau_prev) if self.observer else self._no_estimate
        tau = self.fttsmc.step(nu, nu_r, out.O_p / self.T, tau_d_hat)
        self.nu_prev[:] = nu
        self.tau_prev[:] = saturate(tau, self._tau_max)  # the observer's input is the force applied
        h, s = out.hmpc, out.smpc
        return StepInfo(
            tau=tau,
            tau_d_hat=tau_d_hat,
            nu_r=nu_r,
            w_H=out.w_H,
            iter_H=h.iterations if h else np.nan,
            iter_S=s.iterations if s else np.nan,
            solve_ms_H=h.solve_ms if h else np.nan,
            solve_ms_S=s.solve_ms if s else np.nan,
        )
