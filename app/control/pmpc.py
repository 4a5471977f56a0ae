"""Parallel MPC (Eqs. 23-31): SMPC and HMPC blended by the weight allocator.

Only the sub-controllers with a nonzero weight are solved (Algorithm 1). SMPC carries the
search-phase attitude bounds as soft constraints, HMPC the docking-phase bounds as hard ones. An
infeasible or failed HMPC never stops a run (SPEC section 3): the step falls back to the
exact-penalty form (the soft problem with the docking bounds and a large slack weight), and the
event is recorded with its time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, PMPCConfig, RunConfig, SolverConfig
from app.control.allocator import hmpc_weight
from app.control.mpc import KinematicMPC, MPCSolution, Weights
from app.sim.runner import Event


@dataclass(frozen=True)
class PMPCOutput:
    O_p: NDArray[np.float64]  # blended velocity increment (6,), Eq. 23
    w_H: float
    hmpc: MPCSolution | None
    smpc: MPCSolution | None


# What an event of the PMPC says, by kind (the step-by-step path and the fused batches record alike)
EVENT_DETAILS = {
    "smpc_failed": "SMPC {status}; velocity held",
    "hmpc_infeasible": "HMPC {status}; exact-penalty fallback",
    "fallback_retried": "fallback {status}; retried with {backup}",
    "fallback_failed": "fallback {status}; velocity held",
}


class PMPC:
    """``O_p(k) = w_H O_H(k) + w_S O_S(k)`` for the pose ``eta(k)`` and the velocity ``nu(k-1)``."""

    def __init__(self, cfg: RunConfig, events: list[Event]) -> None:
        p = cfg.pmpc
        self.T, self.Np = cfg.T, p.Np
        self._events = events
        self.hmpc, self.smpc, self.rescue = (kinematic_mpc(cfg, soft) for soft in (False, True, True))
        self.backup = kinematic_mpc(cfg, True, backup_solver(cfg.solver))
        self.configure(cfg)

    def configure(self, cfg: RunConfig) -> None:
        """Weights, bounds and switching samples from ``cfg``; they may change between samples
        (the horizons and the solver may not: they shape the problems)."""
        p = cfg.pmpc
        self._k_T = (cfg.allocator.k_T1, cfg.allocator.k_T2)
        configure_hard(self.hmpc, (self.rescue, self.backup), cfg, cfg.constraints.docking)
        configure_common(self.smpc, cfg)
        self.smpc.set_state_bounds(cfg.constraints.search, cfg.constraints.z_max)
        self.smpc.set_weights(
            Weights(Q=p.Q, R=p.R, P1=p.P1, P2=p.P2, P3=p.P3, P4=p.P4, Pz=p.infeasible_penalty, **ltv_weights(p))
        )

    def weight(self, k: int) -> float:
        """``w_H(k)`` of the weight allocator (Eqs. 29-31)."""
        return hmpc_weight(k, *self._k_T)

    def step(
        self, k: int, eta: NDArray[np.float64], nu_prev: NDArray[np.float64], p_ref: NDArray[np.float64]
    ) -> PMPCOutput:
        w_H = self.weight(k)
        O_p = np.zeros(6)
        hmpc = smpc = None
        if w_H < 1.0:
            smpc = self.smpc.solve(eta, nu_prev, p_ref)
            if smpc.success:
                O_p += (1.0 - w_H) * smpc.u0
            else:
                self.record(k, "smpc_failed", EVENT_DETAILS["smpc_failed"].format(status=smpc.status))
        if w_H > 0.0:
            hmpc = solve_hard(
                self.hmpc,
                (self.rescue, self.backup),
                eta,
                nu_prev,
                p_ref,
                lambda kind, detail: self.record(k, kind, detail),
            )
            if hmpc.success:
                O_p += w_H * hmpc.u0
        return PMPCOutput(O_p, w_H, hmpc, smpc)

    def record(self, k: int, kind: str, detail: str) -> None:
        """An event at sample ``k`` in the controller's list."""
        self._events.append(Event(k, k * self.T, kind, detail))


def kinematic_mpc(cfg: RunConfig, soft: bool, solver: SolverConfig | None = None) -> KinematicMPC:
    """A kinematic MPC of ``cfg``'s horizons and prediction (the solver may be overridden)."""
    p = cfg.pmpc
    return KinematicMPC(soft=soft, T=cfg.T, Np=p.Np, Nc=p.Nc, solver=solver or cfg.solver, prediction=p.prediction)


def backup_solver(solver: SolverConfig) -> SolverConfig:
    """The second solver tried on a sample where the exact-penalty fallback failed: an active-set
    QP solver of another family (daqp is dual, qpoases primal; every other solver's backup is daqp)."""
    return replace(solver, name="qpoases" if solver.name == "daqp" else "daqp")


def ltv_weights(p: PMPCConfig) -> dict[str, float]:
    """The weights that price the levers the LTV prediction frees (SPEC section 3b)."""
    return {
        "roll_weight": p.roll_weight,
        "heading_weight": p.heading_weight,
        "velocity_penalty": p.velocity_bound_penalty,
    }


def configure_common(mpc: KinematicMPC, cfg: RunConfig) -> None:
    """What every sub-problem takes: the input bounds and the LTV speed bounds."""
    mpc.set_input_bounds(cfg.pmpc.u_min, cfg.pmpc.u_max)
    mpc.set_speed_bounds(cfg.pmpc.sway_max, cfg.pmpc.heave_max)


def configure_hard(
    hmpc: KinematicMPC, fallbacks: Sequence[KinematicMPC], cfg: RunConfig, attitude: AttitudeBounds
) -> None:
    """HMPC (Eq. 27) and its exact-penalty fallbacks, all with the hard bounds ``attitude``."""
    p = cfg.pmpc
    configure_common(hmpc, cfg)
    hmpc.set_state_bounds(attitude, cfg.constraints.z_max)
    hmpc.set_weights(Weights(Q=p.Q, R=p.R, **ltv_weights(p)))
    for fallback in fallbacks:
        configure_common(fallback, cfg)
        fallback.set_state_bounds(attitude, cfg.constraints.z_max)
        fallback.set_weights(exact_penalty_weights(p))


def exact_penalty_weights(p: PMPCConfig) -> Weights:
    """Weights of the exact-penalty fallback: the soft form with every slack priced at ``infeasible_penalty``."""
    penalty = p.infeasible_penalty
    return Weights(Q=p.Q, R=p.R, P1=1.0, P2=1.0, P3=penalty, P4=penalty, Pz=penalty, **ltv_weights(p))


def solve_hard(
    hmpc: KinematicMPC,
    fallbacks: Sequence[KinematicMPC],
    eta: NDArray[np.float64],
    nu_prev: NDArray[np.float64],
    p_ref: NDArray[np.float64],
    record: Callable[[str, str], None],
) -> MPCSolution:
    """HMPC (Eq. 27); if it is infeasible or fails, the exact-penalty ``fallbacks`` in turn (SPEC
    section 3): the soft form with the same bounds, then the same problem with a second solver.

    ``record(kind, detail)`` receives the events; the returned solution carries every solve's
    iterations and time. When every fallback fails, ``success`` is False: hold the velocity.
    LTV: the fallbacks are linearised where HMPC was, around the shifted previous solution.
    """
    # LTV: a failed solve resets HMPC's warm start, which the fallbacks must linearise around
    nominal = hmpc.nominal.copy() if hmpc.prediction == "ltv" else None
    sol = hmpc.solve(eta, nu_prev, p_ref)
    if sol.success:
        return sol
    record("hmpc_infeasible", EVENT_DETAILS["hmpc_infeasible"].format(status=sol.status))
    iterations, solve_ms = sol.iterations, sol.solve_ms
    for attempt, fallback in enumerate(fallbacks):
        if attempt:
            record(
                "fallback_retried",
                EVENT_DETAILS["fallback_retried"].format(status=sol.status, backup=fallback.solver_name),
            )
        sol = fallback.solve(eta, nu_prev, p_ref, nominal)
        iterations, solve_ms = _add(iterations, sol.iterations), solve_ms + sol.solve_ms
        if sol.success:
            break
    else:
        record("fallback_failed", EVENT_DETAILS["fallback_failed"].format(status=sol.status))
    return MPCSolution(sol.u0, sol.success, sol.status, iterations, solve_ms)


def _add(a: float, b: float) -> float:
    return a + b if not (math.isnan(a) or math.isnan(b)) else math.nan
