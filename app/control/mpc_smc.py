"""MPC-SMC baseline (paper section 4.2, SPEC section 5): kinematic HMPC with a conventional SMC.

Kinematics loop: the HMPC of Eq. 27 alone, hard constraints throughout, no SMPC and no weight
allocator. The attitude bounds are the scenario's phase bounds imposed as hard constraints:
the search bounds before ``k_T1``, the docking bounds from ``k_T1`` on. Without an allocator there
is no transition to blend over, so the bounds switch in one step at the start of the transition,
the earliest sample at which the mission asks for the docking bounds (the measures hold the
transition and the docking phase to the docking bounds). An infeasible HMPC falls back to the
exact-penalty form with the current bounds, exactly as in the PMPC (:func:`app.control.pmpc.solve_hard`).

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

from functools import cache, partial

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import RunConfig, SMCConfig
from app.control.phase_bounds import PhaseBounds
from app.control.pmpc import backup_solver, configure_hard, kinematic_mpc, solve_hard
from app.sim.buffered import BufferedFunction
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel, internal_forces
from app.sim.params import VehicleParams
from app.sim.runner import Event, StepInfo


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


@cache
def smc_step(params: VehicleParams, T: float) -> ca.Function:
    """:func:`smc_function` compiled, built once per process and only when its library is missing."""
    key = shape_key(("app.control.mpc_smc", "app.sim.model"), params=params, T=T)
    return compiled("smc", lambda: smc_function(VehicleModel(params), T), key)


class SMC:
    """Drives the body velocity ``nu`` to ``nu_r`` with a boundary-layer sliding mode."""

    def __init__(self, model: VehicleModel, T: float, cfg: SMCConfig) -> None:
        self._step = BufferedFunction(smc_step(model.params, T))
        for name in ("lam", "K", "phi"):
            self._step.inputs[name][:] = getattr(cfg, name)

    def step(
        self, nu: NDArray[np.float64], nu_r: NDArray[np.float64], nu_r_dot: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The control ``tau`` (6,) for this sample; advances the surface integral."""
        out = self._step(nu=nu, nu_r=nu_r, nu_r_dot=nu_r_dot)
        self._step.inputs["int_e"][:] = out["int_e_next"]
        return out["tau"]


class MPCSMC:
    name = "mpc-smc"

    def __init__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> None:
        """``reference`` holds ``p_d`` at every sample of the run and ``Np`` beyond, (steps + Np + 1, 3)."""
        self.events: list[Event] = []
        p = cfg.pmpc
        self.T, self.Np = cfg.T, p.Np
        self.reference = reference
        self.hmpc = kinematic_mpc(cfg, soft=False)
        self.fallbacks = (kinematic_mpc(cfg, soft=True), kinematic_mpc(cfg, True, backup_solver(cfg.solver)))
        self._cfg = cfg
        self._bounds = PhaseBounds(cfg.constraints, cfg.allocator.k_T1)
        self.smc = SMC(model, cfg.T, cfg.smc)
        self._nu_prev = np.asarray(cfg.initial.nu0, dtype=float).copy()
        self._no_estimate = np.full(6, np.nan)

    def _phase_bounds(self, k: int) -> None:
        """Search bounds before ``k_T1``, docking bounds from it on (hard in HMPC and its fallbacks)."""
        if (bounds := self._bounds.changed(k)) is not None:
            configure_hard(self.hmpc, self.fallbacks, self._cfg, bounds)

    def _record(self, k: int, kind: str, detail: str) -> None:
        self.events.append(Event(k, k * self.T, kind, detail))

    def step(self, k: int, x: NDArray[np.float64]) -> StepInfo:
        eta, nu = x[:6], x[6:]
        self._phase_bounds(k)
        p_ref = self.reference[k + 1 : k + 1 + self.Np]
        sol = solve_hard(self.hmpc, self.fallbacks, eta, self._nu_prev, p_ref, partial(self._record, k))
        O_H = sol.u0 if sol.success else np.zeros(6)
        nu_r = self._nu_prev + O_H  # Eq. 37
        tau = self.smc.step(nu, nu_r, O_H / self.T)
        self._nu_prev[:] = nu
        return StepInfo(
            tau=tau,
            tau_d_hat=self._no_estimate,
            nu_r=nu_r,
            w_H=1.0,
            iter_H=sol.iterations,
            solve_ms_H=sol.solve_ms,
        )
