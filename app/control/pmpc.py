"""Parallel MPC (Eqs. 23-31): SMPC and HMPC blended by the weight allocator.

Only the sub-controllers with a nonzero weight are solved (Algorithm 1). SMPC carries the
search-phase attitude bounds as soft constraints, HMPC the docking-phase bounds as hard ones. An
infeasible or failed HMPC never stops a run (SPEC section 3): the step falls back to the
exact-penalty form (the soft problem with the docking bounds and a large slack weight), and the
event is recorded with its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig
from app.control.allocator import hmpc_weight
from app.control.mpc import KinematicMPC, MPCSolution, Weights
from app.sim.runner import Event


@dataclass(frozen=True)
class PMPCOutput:
    O_p: NDArray[np.float64]  # blended velocity increment (6,), Eq. 23
    w_H: float
    hmpc: MPCSolution | None
    smpc: MPCSolution | None


class PMPC:
    """``O_p(k) = w_H O_H(k) + w_S O_S(k)`` for the pose ``eta(k)`` and the velocity ``nu(k-1)``."""

    def __init__(self, cfg: RunConfig, events: list[Event]) -> None:
        p = cfg.pmpc
        self.T, self.Np = cfg.T, p.Np
        self._k_T = (cfg.allocator.k_T1, cfg.allocator.k_T2)
        self._events = events
        build = lambda soft: KinematicMPC(soft=soft, T=cfg.T, Np=p.Np, Nc=p.Nc, solver=cfg.solver)  # noqa: E731
        self.hmpc, self.smpc, self.rescue = build(False), build(True), build(True)
        for mpc in (self.hmpc, self.smpc, self.rescue):
            mpc.set_input_bounds(p.u_min, p.u_max)
        z_max = cfg.constraints.z_max
        self.hmpc.set_state_bounds(cfg.constraints.docking, z_max)
        self.smpc.set_state_bounds(cfg.constraints.search, z_max)
        self.rescue.set_state_bounds(cfg.constraints.docking, z_max)
        self.hmpc.set_weights(Weights(Q=p.Q, R=p.R))
        self.smpc.set_weights(Weights(Q=p.Q, R=p.R, P1=p.P1, P2=p.P2, P3=p.P3, P4=p.P4, Pz=p.infeasible_penalty))
        penalty = p.infeasible_penalty
        self.rescue.set_weights(Weights(Q=p.Q, R=p.R, P1=1.0, P2=1.0, P3=penalty, P4=penalty, Pz=penalty))

    def step(self, k: int, eta: NDArray[np.float64], nu_prev: NDArray[np.float64], p_ref: NDArray[np.float64]) -> PMPCOutput:
        w_H = hmpc_weight(k, *self._k_T)
        O_p = np.zeros(6)
        hmpc = smpc = None
        if w_H < 1.0:
            smpc = self.smpc.solve(eta, nu_prev, p_ref)
            if smpc.success:
                O_p += (1.0 - w_H) * smpc.u0
            else:
                self._record(k, "smpc_failed", f"SMPC {smpc.status}; velocity held")
        if w_H > 0.0:
            hmpc = self.hmpc.solve(eta, nu_prev, p_ref)
            if not hmpc.success:
                self._record(k, "hmpc_infeasible", f"HMPC {hmpc.status}; exact-penalty fallback")
                rescue = self.rescue.solve(eta, nu_prev, p_ref)
                hmpc = MPCSolution(rescue.u0, rescue.success, rescue.status, _add(hmpc.iterations, rescue.iterations),
                                   hmpc.solve_ms + rescue.solve_ms)
                if not rescue.success:
                    self._record(k, "fallback_failed", f"fallback {rescue.status}; velocity held")
            if hmpc.success:
                O_p += w_H * hmpc.u0
        return PMPCOutput(O_p, w_H, hmpc, smpc)

    def _record(self, k: int, kind: str, detail: str) -> None:
        self._events.append(Event(k, k * self.T, kind, detail))


def _add(a: float, b: float) -> float:
    return a + b if not (math.isnan(a) or math.isnan(b)) else math.nan
