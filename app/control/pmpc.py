"""Parallel MPC (Eqs. 23-31): SMPC and HMPC blended by the weight allocator.

Only the sub-controllers with a nonzero weight are solved (Algorithm 1). SMPC carries the
search-phase attitude bounds as soft constraints, HMPC the docking-phase bounds as hard ones. An
infeasible or failed HMPC never stops a run (SPEC section 3): the sample falls back to the
exact-penalty form (the soft problem with the docking bounds and a large slack weight), then to
the same problem with a second solver, and the event is recorded with its time. This module
builds and configures the problems; the sample (blend and fallback chain) is composed once in
app.control.algorithm1.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from functools import partial

import numpy as np

from app.config.schema import AttitudeBounds, PMPCConfig, RunConfig, SolverConfig
from app.control.mpc import KinematicMPC, Weights, kinematic_solver
from app.control.subproblems import PMPC_CHAIN, Chain
from app.sim.model import VehicleModel, current_velocity
from app.sim.params import VEHICLES


class PMPC:
    """The PMPC's sub-problems (Eqs. 27-28 and the fallbacks of SPEC section 3); a sample of it, with
    the weight allocator (app.control.allocator), is composed in app.control.algorithm1.pmpc."""

    def __init__(self, cfg: RunConfig) -> None:
        self.T, self.Np = cfg.T, cfg.pmpc.Np
        self.mpcs = kinematic_mpcs(cfg, PMPC_CHAIN)
        self.configure(cfg)

    def configure(self, cfg: RunConfig) -> None:
        """Weights and bounds from ``cfg``; they may change between samples (the horizons and the
        solver may not: they shape the problems)."""
        p, smpc = cfg.pmpc, self.mpcs[PMPC_CHAIN.role("soft").name]
        configure_hard(self.mpcs, PMPC_CHAIN, cfg, cfg.constraints.docking)
        configure_common(smpc, cfg)
        smpc.set_state_bounds(cfg.constraints.search, cfg.constraints.z_max)
        smpc.set_weights(
            Weights(Q=p.Q, R=p.R, P1=p.P1, P2=p.P2, P3=p.P3, P4=p.P4, Pz=p.infeasible_penalty, **ltv_weights(p))
        )


def kinematic_mpc(cfg: RunConfig, soft: bool, solver: SolverConfig | None = None) -> KinematicMPC:
    """A kinematic MPC of ``cfg``'s horizons and prediction (the solver may be overridden)."""
    p = cfg.pmpc
    return KinematicMPC(soft=soft, T=cfg.T, Np=p.Np, Nc=p.Nc, solver=solver or cfg.solver, prediction=p.prediction)


def kinematic_mpcs(cfg: RunConfig, chain: Chain) -> dict[str, KinematicMPC]:
    """The problems of ``chain``'s sub-problems, by name: each of its form, on its solver."""
    solvers = {"run": cfg.solver, "backup": backup_solver(cfg.solver)}
    return {row.name: kinematic_mpc(cfg, row.soft, solvers[row.solver]) for row in chain}


def kinematic_pieces(cfg: RunConfig) -> list[Callable[[], object]]:
    """The builders of the native libraries of ``cfg``'s kinematic MPCs (app.prepare): the QP data of
    the hard and the soft form (ipopt's problems are not compiled)."""
    if cfg.solver.name == "ipopt":
        return []
    p = cfg.pmpc
    return [partial(kinematic_solver, p.prediction, soft, cfg.T, p.Np, p.Nc, cfg.solver) for soft in (True, False)]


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


def input_bounds(cfg: RunConfig) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(u_min, u_max)`` (6,) of every increment: ``pmpc.u_min/u_max``, with ``pmpc.increment_bounds =
    actuators`` also within ``T tau_max_i / M_ii`` (the velocity change the limited force gives over a
    sample, added mass included; nothing where ``vehicle.tau_max`` is unset)."""
    lo, hi = np.asarray(cfg.pmpc.u_min, dtype=float), np.asarray(cfg.pmpc.u_max, dtype=float)
    if cfg.pmpc.increment_bounds == "actuators" and cfg.vehicle.tau_max is not None:
        authority = cfg.T * np.asarray(cfg.vehicle.tau_max) / np.diag(VehicleModel(VEHICLES[cfg.vehicle.params]).M)
        lo, hi = np.maximum(lo, -authority), np.minimum(hi, authority)
    return tuple(lo.tolist()), tuple(hi.tolist())


def configure_common(mpc: KinematicMPC, cfg: RunConfig) -> None:
    """What every sub-problem takes: the input bounds and the LTV speed bounds."""
    mpc.set_input_bounds(*input_bounds(cfg))
    mpc.set_speed_bounds(cfg.pmpc.sway_max, cfg.pmpc.heave_max)
    mpc.set_water(heading_water(cfg))


def heading_water(cfg: RunConfig) -> tuple[float, float, float]:
    """The current the LTV heading target allows for (NED, m/s): ``current`` under
    ``pmpc.heading_reference = water``, none (the path tangent) otherwise."""
    if cfg.pmpc.heading_reference != "water":
        return (0.0, 0.0, 0.0)
    x, y, z = current_velocity(cfg.current.speed, cfg.current.heading)
    return float(x), float(y), float(z)


def configure_hard(mpcs: Mapping[str, KinematicMPC], chain: Chain, cfg: RunConfig, attitude: AttitudeBounds) -> None:
    """HMPC (Eq. 27) and its exact-penalty fallbacks of ``chain``, all with the hard bounds ``attitude``."""
    p = cfg.pmpc
    for row in chain.hard:
        mpc = mpcs[row.name]
        configure_common(mpc, cfg)
        mpc.set_state_bounds(attitude, cfg.constraints.z_max)
        mpc.set_weights(Weights(Q=p.Q, R=p.R, **ltv_weights(p)) if row.role == "hard" else exact_penalty_weights(p))


def exact_penalty_weights(p: PMPCConfig) -> Weights:
    """Weights of the exact-penalty fallback: the soft form with every slack priced at ``infeasible_penalty``."""
    penalty = p.infeasible_penalty
    return Weights(Q=p.Q, R=p.R, P1=1.0, P2=1.0, P3=penalty, P4=penalty, Pz=penalty, **ltv_weights(p))
