"""Parallel MPC (Eqs. 23-31): SMPC and HMPC blended by the weight allocator.

Only the sub-controllers with a nonzero weight are solved (Algorithm 1). SMPC carries the
search-phase attitude bounds as soft constraints, HMPC the docking-phase bounds as hard ones. An
infeasible or failed HMPC never stops a run (SPEC section 3): the step falls back to the
exact-penalty form (the soft problem with the docking bounds and a large slack weight), and the
event is recorded with its time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.config.schema import PMPCConfig, RunConfig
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
        self._events = events
        build = lambda soft: KinematicMPC(soft=soft, T=cfg.T, Np=p.Np, Nc=p.Nc, solver=cfg.solver)
        self.hmpc, self.smpc, self.rescue = build(False), build(True), build(True)
        self.configure(cfg)

    def configure(self, cfg: RunConfig) -> None:
        """Weights, bounds and switching samples from ``cfg``; they may change between samples
        (the horizons and the solver may not: they shape the problems)."""
        p = cfg.pmpc
        self._k_T = (cfg.allocator.k_T1, cfg.allocator.k_T2)
        for mpc in (self.hmpc, self.smpc, self.rescue):
            mpc.set_input_bounds(p.u_min, p.u_max)
        z_max = cfg.constraints.z_max
        self.hmpc.set_state_bounds(cfg.constraints.docking, z_max)
        self.smpc.set_state_bounds(cfg.constraints.search, z_max)
        self.rescue.set_state_bounds(cfg.constraints.docking, z_max)
        self.hmpc.set_weights(Weights(Q=p.Q, R=p.R))
        self.smpc.set_weights(Weights(Q=p.Q, R=p.R, P1=p.P1, P2=p.P2, P3=p.P3, P4=p.P4, Pz=p.infeasible_penalty))
        self.rescue.set_weights(exact_penalty_weights(p))

    def step(
        self, k: int, eta: NDArray[np.float64], nu_prev: NDArray[np.float64], p_ref: NDArray[np.float64]
    ) -> PMPCOutput:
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
            hmpc = solve_hard(
                self.hmpc, self.rescue, eta, nu_prev, p_ref, lambda kind, detail: self._record(k, kind, detail)
            )
            if hmpc.success:
                O_p += w_H * hmpc.u0
        return PMPCOutput(O_p, w_H, hmpc, smpc)

    def _record(self, k: int, kind: str, detail: str) -> None:
        self._events.append(Event(k, k * self.T, kind, detail))


def exact_penalty_weights(p: PMPCConfig) -> Weights:
    """Weights of the exact-penalty fallback: the soft form with every slack priced at ``infeasible_penalty``."""
    penalty = p.infeasible_penalty
    return Weights(Q=p.Q, R=p.R, P1=1.0, P2=1.0, P3=penalty, P4=penalty, Pz=penalty)


def solve_hard(
    hmpc: KinematicMPC,
    rescue: KinematicMPC,
    eta: NDArray[np.float64],
    nu_prev: NDArray[np.float64],
    p_ref: NDArray[np.float64],
    record: Callable[[str, str], None],
) -> MPCSolution:
    """HMPC (Eq. 27); if it is infeasible or fails, the exact-penalty ``rescue`` (SPEC section 3).

    ``record(kind, detail)`` receives the events; the returned solution carries both solves'
    iterations and time. When the fallback fails too, ``success`` is False: hold the velocity.
    """
    sol = hmpc.solve(eta, nu_prev, p_ref)
    if sol.success:
        return sol
    record("hmpc_infeasible", f"HMPC {sol.status}; exact-penalty fallback")
    fallback = rescue.solve(eta, nu_prev, p_ref)
    if not fallback.success:
        record("fallback_failed", f"fallback {fallback.status}; velocity held")
    return MPCSolution(
        fallback.u0,
        fallback.success,
        fallback.status,
        _add(sol.iterations, fallback.iterations),
        sol.solve_ms + fallback.solve_ms,
    )


def _add(a: float, b: float) -> float:
    return a + b if not (math.isnan(a) or math.isnan(b)) else math.nan
