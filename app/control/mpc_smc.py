"""MPC-SMC baseline (paper section 4.2, SPEC section 5): kinematic HMPC with a conventional SMC.

Kinematics loop: the HMPC of Eq. 27 alone, hard constraints throughout, no SMPC and no weight
allocator. The attitude bounds are the scenario's phase bounds imposed as hard constraints:
the search bounds before the transition starts (``k_T1``, or the range trigger), the docking bounds from it on. Without an allocator there
is no transition to blend over, so the bounds switch in one step at the start of the transition,
the earliest sample at which the mission asks for the docking bounds (the measures hold the
transition and the docking phase to the docking bounds). An infeasible HMPC falls back to the
exact-penalty form with the current bounds, exactly as in the PMPC (:func:`app.control.algorithm1.hard_chain`).

Dynamics loop: the same coupling as the PMPC-FTTSMC, ``nu_r(k) = nu(k-1) + O_H(k)``,
``nu_r_dot(k) = O_H(k) / T`` (Eq. 37), tracked by a conventional sliding-mode controller with a
linear surface and a boundary layer, and no disturbance observer (``tau_d_hat`` is reported NaN):

    e = nu - nu_r,   s = e + lam * integral(e)                       (integral as T * sum)
    tau = C(nu) nu + D(nu) nu + M (nu_r_dot - lam e) - K sat(s / phi)

The first part is the model-based equivalent control (the same model functions as Eq. 41), so
``M s_dot = tau_d - K sat(s / phi)``: the sliding condition holds wherever ``K_i > |tau_d,i|``.

Tuning (fair, not made to lose; docs/baselines.md): ``lam = C1`` of the FTTSMC, so on the sliding
surface both controllers have the same linear error pole (the FTTSMC adds its fractional term on
top); ``K = 30 N (N m)`` per axis, three times the amplitude of Eq. 54; ``phi_i = 2 T K_i / M_ii``,
so inside the layer the switching term is the linear gain ``K / (M phi) = 1 / (2 T) = 50 1/s`` on
``s``, faster than the FTTSMC's reaching law and still free of sampled-loop ringing.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, RunConfig, SMCConfig
from app.control.algorithm1 import mpc_smc_sample
from app.control.allocator import WeightAllocator, allocator_step
from app.control.composition import Block, OnNumbers, Sample
from app.control.phase_bounds import PhaseBounds
from app.control.pmpc import configure_hard, kinematic_mpcs, kinematic_pieces
from app.control.subproblems import MPC_SMC_CHAIN
from app.messages import Event
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel, internal_forces
from app.sim.params import VEHICLES, VehicleParams


def smc_function(model: VehicleModel, T: float) -> ca.Function:
    """``(nu, nu_r, nu_r_dot, int_e, lam, K, phi) -> (tau, s, int_e_next)``, all (6,)."""
    nu, nu_r, nu_r_dot, int_e = (ca.SX.sym(n, 6) for n in ("nu", "nu_r", "nu_r_dot", "int_e"))
    lam, K, phi = (ca.SX.sym(n, 6) for n in ("lam", "K", "phi"))
    e = nu - nu_r
    int_e_next = int_e + T * e
    s = e + lam * int_e_next
    sat = ca.fmin(ca.fmax(s / phi, -1.0), 1.0)
    M = np.diag(model.M)
    tau = internal_forces(model.params, nu) + M * (nu_r_dot - lam * e) - K * sat
    names = ["nu", "nu_r", "nu_r_dot", "int_e", "lam", "K", "phi"]
    return ca.Function(
        "smc", [nu, nu_r, nu_r_dot, int_e, lam, K, phi], [tau, s, int_e_next], names, ["tau", "s", "int_e_next"]
    )


def smc_step(params: VehicleParams, T: float) -> ca.Function:
    """:func:`smc_function` compiled, built only when its library is missing (kept in app.sim.cache)."""
    key = shape_key(("app.control.mpc_smc", "app.sim.model"), params=params, T=T)
    return compiled("smc", lambda: smc_function(VehicleModel(params), T), key)


class SMC(BufferedBlock):
    """Drives the body velocity ``nu`` to ``nu_r`` with a boundary-layer sliding mode."""

    PARAMETERS = ("lam", "K", "phi")
    STATE = ("int_e",)  # the surface integral

    def __init__(self, model: VehicleModel, T: float, cfg: SMCConfig) -> None:
        super().__init__(smc_step(model.params, T))
        for name in self.PARAMETERS:
            self.buffer.inputs[name][:] = getattr(cfg, name)


class MPCSMC:
    """The MPC-SMC baseline: HMPC and its fallbacks (:data:`MPC_SMC_CHAIN`) and the :class:`SMC`,
    composed by app.control.algorithm1.mpc_smc_sample."""

    name = "mpc-smc"
    chain = MPC_SMC_CHAIN

    def __init__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> None:
        """``reference`` holds ``p_d`` at every sample of the run and ``Np`` beyond, (steps + Np + 1, 3)."""
        self.events: list[Event] = []
        p = cfg.pmpc
        self.T, self.Np = cfg.T, p.Np
        self.reference = reference
        self.mpcs = kinematic_mpcs(cfg, self.chain)
        self._cfg = cfg
        self.allocator = WeightAllocator(cfg)
        self.smc = SMC(model, cfg.T, cfg.smc)
        bounds = PhaseBounds(cfg.constraints, self._impose)
        bounds(docking=False)  # the search phase's until the composition says otherwise
        self.blocks: dict[str, Block | OnNumbers] = {"allocator": self.allocator, "bounds": bounds, "smc": self.smc}
        self._nu_prev = np.asarray(cfg.initial.nu0, dtype=float).copy()

    @staticmethod
    def pieces(cfg: RunConfig) -> list[Callable[[], object]]:
        """The builders of its native libraries, slowest first (app.prepare)."""
        return [*kinematic_pieces(cfg), partial(smc_step, VEHICLES[cfg.vehicle.params], cfg.T), allocator_step]

    @property
    def sample(self) -> Sample:
        return mpc_smc_sample

    def carried(self) -> dict[str, NDArray[np.float64]]:
        state = {"nu_prev": self._nu_prev, **self.smc.state, **self.allocator.state}
        state.update(self.chain.carried(self.mpcs))
        return state

    def before(self, k: int) -> None:
        """Nothing: the phase bounds switch inside the composition (the ``bounds`` block)."""

    def _impose(self, bounds: AttitudeBounds) -> None:
        """The phase's attitude bounds, hard in HMPC and its fallbacks."""
        configure_hard(self.mpcs, self.chain, self._cfg, bounds)
