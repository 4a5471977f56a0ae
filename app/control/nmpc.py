"""Traditional MPC baseline (paper section 4.2, SPEC section 5): one nonlinear MPC over Eqs. 1-2.

The decision variables are the forces ``tau(k+j|k)``, ``j = 0..Nc-1``, held from ``Nc`` on (the
PMPC's convention for its increments); the prediction is the vehicle model itself (Eqs. 1-2 from
:func:`app.sim.model.state_derivative`, integrated over each sample by :func:`app.sim.plant.rk4`
with the force held), without a disturbance model and without an observer. Cost, with the PMPC's
``Np``, ``Nc`` and ``Q`` (Eq. 27 with forces in place of increments):

    sum_{i=1..Np} ||p(k+i|k) - p_d(k+i)||_Q^2 + sum_{j=0..Nc-1} ||tau(k+j|k)||_{R_tau}^2

subject to the hard roll/pitch bounds of the current phase and ``z <= z_max`` at every predicted
sample, and optional force bounds. The phase bounds switch where the transition starts, as in the MPC-SMC baseline.

Transcriptions (``nmpc.transcription``, docs/baselines.md), both solved by ipopt with the exact
Hessian, the same cost, bounds, scaling and warm start:

- ``multiple-shooting``: the predicted states ``x(k+i|k)`` are decision variables tied by the
  defects ``x(k+i+1|k) = F(x(k+i|k), tau)``, ``F`` being ``nmpc.substeps`` RK4 sub-steps (default 2
  of 5 ms: one 10 ms RK4 step goes unstable once the sway damping ``Y_v|v|`` passes the RK4
  stability limit, near 7 m/s of sway (SPEC section 1), a speed this controller reaches on the
  spiral). The exact Hessian of the nested RK4 stages is most of a solve. (Single shooting would
  nest 35 of these maps; with a limited-memory Hessian ipopt needed about 240 iterations, with a
  Gauss-Newton one it did not converge in 500.)
- ``collocation`` (the default): direct collocation, Radau IIA of degree 2 on each sample, the
  force held over the sample as above. The decision variables are the states at the two
  collocation points of every sample, the second being the sample's end ``x(k+i+1|k)``; the
  constraints are Eqs. 1-2 at the collocation points. Each constraint involves the model once, so
  its derivatives are local and cheap, and Radau IIA is L-stable: no stability limit in sway, no
  sub-steps. Its order (3 over a 10 ms sample) keeps the predicted states within about 2e-5 m of
  the multiple-shooting ones.

The state bounds apply to the sample ends in both.

Scaling: the force variables are stored as the velocity change they cause in one sample,
``w = T M^-1 tau``, which brings them to the order of the PMPC's increments (forces reach 1e4-1e5 N
in sway, 1e1 N m in roll). The weight ``R_tau`` applies to ``tau`` itself
(:class:`app.config.schema.NMPCConfig` explains its default).

The NLP is built once, parametric in the current state, the references and the weights; the
bounds are solver inputs. Warm start: the previous solution shifted by one sample (Remark 6).
A failed solve never stops a run: the event is recorded and the previous plan is applied, its
next force (held past ``Nc``), until a solve succeeds again.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, RunConfig
from app.control.algorithm1 import nmpc_sample
from app.control.allocator import WeightAllocator, allocator_step
from app.control.composition import Block, OnNumbers, Sample
from app.control.layout import Layout
from app.control.mpc import KinematicMPC
from app.control.phase_bounds import PhaseBounds
from app.control.subproblems import NO_CHAIN
from app.messages import Event
from app.sim.buffered import BufferedFunction
from app.sim.cache import cached
from app.sim.fresh import renewable
from app.sim.model import VehicleModel, mass_matrix, state_derivative
from app.sim.params import VehicleParams
from app.sim.plant import rk4

N_X = 12  # state [eta, nu]
N_TAU = 6
COLLOCATION_DEGREE = 2  # Radau IIA points per sample (order 3)
Transcription = Literal["multiple-shooting", "collocation"]
EVENTS = {"nmpc_failed": "the mpc baseline's NLP did not converge; the previous plan was reused"}  # kind: meaning


def nlp_parameters(Np: int) -> Layout:
    """The NLP's parameter vector: the state ``x(k)``, ``p_ref`` (3 Np,: (Np, 3) row-major), ``Q``, ``R_tau``."""
    return Layout({"x": N_X, "p_ref": 3 * Np, "Q": 3, "R_tau": N_TAU})


def nlp_decision(Np: int, Nc: int, transcription: Transcription) -> Layout:
    """The NLP's decision vector: ``vec(W)`` (6 Nc, the scaled forces by sample) and ``vec(X)`` (each
    sample's :func:`states_per_sample` predicted states, the last its end)."""
    return Layout({"W": N_TAU * Nc, "X": N_X * states_per_sample(transcription) * Np})


def shooting_map(model: VehicleModel, T: float, substeps: int) -> ca.Function:
    """``x(k+1) = F(x(k), tau)`` of the prediction: Eqs. 1-2 with ``tau`` held and no disturbance."""
    x, tau = ca.SX.sym("x", N_X), ca.SX.sym("tau", N_TAU)
    zero = ca.SX.zeros(N_TAU)
    x_next = rk4(lambda x: state_derivative(model.params, x, tau, zero), x, T, substeps)
    return ca.Function("F", [x, tau], [x_next], ["x", "tau"], ["x_next"])


def states_per_sample(transcription: Transcription) -> int:
    """How many predicted states one sample holds in the decision vector; the last is its end."""
    return COLLOCATION_DEGREE if transcription == "collocation" else 1


def _multiple_shooting(
    par: VehicleParams, T: float, substeps: int, x0: ca.SX, X: ca.SX, taus: list[ca.SX]
) -> list[ca.SX]:
    """The defects ``x(k+i+1|k) - F(x(k+i|k), tau)`` of every sample; ``X`` is (12, Np)."""
    F = shooting_map(VehicleModel(par), T, substeps)
    ends = [x0] + [X[:, i] for i in range(X.shape[1])]
    return [ends[i + 1] - F(ends[i], tau) for i, tau in enumerate(taus)]


def _collocation(par: VehicleParams, T: float, x0: ca.SX, X: ca.SX, taus: list[ca.SX]) -> list[ca.SX]:
    """Radau IIA collocation equations of every sample; ``X`` is (12 d, Np), column i holding the
    states at the d collocation points of sample i (the last one at its end)."""
    d = COLLOCATION_DEGREE
    C, _, _ = ca.collocation_coeff(ca.collocation_points(d, "radau"))  # C (d+1, d): derivative weights
    x, tau = ca.SX.sym("x", N_X), ca.SX.sym("tau", N_TAU)
    f = ca.Function("f", [x, tau], [state_derivative(par, x, tau, ca.SX.zeros(N_TAU))])
    equations = []
    start = x0
    for i, tau in enumerate(taus):
        points = [start] + [X[N_X * j : N_X * (j + 1), i] for j in range(d)]
        for j in range(d):
            slope = sum(float(C[r, j]) * points[r] for r in range(d + 1))
            equations.append(slope - T * f(points[j + 1], tau))
        start = points[-1]
    return equations


@cached
def nmpc_solver(
    par: VehicleParams,
    T: float,
    Np: int,
    Nc: int,
    substeps: int,
    max_iter: int,
    tol: float,
    transcription: Transcription = "collocation",
) -> ca.Function:
    """The NLP as one ipopt function, kept in the process's cache (app.sim.cache) for each shape;
    renewable (app.sim.fresh): each run evaluates its own copy.

    Decision vector ``[vec(W) (6 Nc), vec(X) (12 s Np)]`` with ``W`` the scaled forces ``T M^-1 tau``
    and ``X`` the ``s`` predicted states per sample (:func:`states_per_sample`), the last of each
    being ``x(k+i|k)``, ``i = 1..Np``. Parameters ``[x(k) (12), vec(p_ref) (3 Np), Q (3), R_tau (6)]``.
    Constraints: the transcription's equations (= 0).
    """
    force_scale = np.diag(mass_matrix(par)) / T  # tau = force_scale * w
    s = states_per_sample(transcription)
    W, X = ca.SX.sym("W", N_TAU, Nc), ca.SX.sym("X", N_X * s, Np)
    x0, p_ref = ca.SX.sym("x0", N_X), ca.SX.sym("p_ref", 3, Np)
    Q, R_tau = ca.SX.sym("Q", 3), ca.SX.sym("R_tau", N_TAU)
    taus = [ca.SX(force_scale) * W[:, min(i, Nc - 1)] for i in range(Np)]
    if transcription == "collocation":
        equations = _collocation(par, T, x0, X, taus)
    else:
        equations = _multiple_shooting(par, T, substeps, x0, X, taus)
    cost = ca.SX(0)
    for i in range(Np):
        error = X[N_X * (s - 1) : N_X * (s - 1) + 3, i] - p_ref[:, i]
        cost += ca.dot(Q * error, error)
    R_w = R_tau * force_scale**2
    for j in range(Nc):
        cost += ca.dot(R_w * W[:, j], W[:, j])
    nlp = {
        "x": nlp_decision(Np, Nc, transcription).join({"W": ca.vec(W), "X": ca.vec(X)}),
        "p": nlp_parameters(Np).join({"x": x0, "p_ref": ca.vec(p_ref), "Q": Q, "R_tau": R_tau}),
        "f": cost,
        "g": ca.vertcat(*equations),
    }
    opts: dict[str, Any] = {
        "print_time": False,
        "error_on_fail": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter},
    }
    return renewable(ca.nlpsol("nmpc", "ipopt", nlp, opts))


class NMPC:
    """The ``mpc`` baseline: forces from one NLP per sample; reports ipopt's record as the H solve."""

    name = "mpc"
    chain = NO_CHAIN
    # The NMPC is its own block, on numbers only (app.control.composition.OnNumbers): called on ``x`` and
    # ``p_ref`` (app.control.algorithm1.nmpc_sample), it returns these
    returns: ClassVar[Mapping[str, int]] = MappingProxyType({"tau": 6, "nu_r": 6, "iterations": 1, "solve_ms": 1})

    def __init__(self, cfg: RunConfig, model: VehicleModel, reference: NDArray[np.float64]) -> None:
        """``reference`` holds ``p_d`` at every sample of the run and ``Np`` beyond, (steps + Np + 1, 3)."""
        self.events: list[Event] = []
        n = cfg.nmpc
        self.T, self.Np, self.Nc = cfg.T, cfg.pmpc.Np, cfg.pmpc.Nc
        self.reference = reference
        self._force_scale = np.diag(model.M) / cfg.T
        self._solve = BufferedFunction(
            nmpc_solver(model.params, cfg.T, self.Np, self.Nc, n.substeps, n.max_iter, cfg.solver.tol, n.transcription)
        )
        self._n_s = N_X * states_per_sample(n.transcription)  # decision variables per sample
        self.parameters, self.decision = nlp_parameters(self.Np), nlp_decision(self.Np, self.Nc, n.transcription)
        self._guess, self._opt = self._solve.inputs["x0"], self._solve.outputs["x"]
        self._p = self._solve.inputs["p"]
        self.parameters.set(self._p, Q=cfg.pmpc.Q, R_tau=n.R_tau)
        scaled = math.inf if n.tau_max is None else np.tile(np.asarray(n.tau_max) / self._force_scale, self.Nc)
        self.decision.set(self._solve.inputs["ubx"], W=scaled)
        self.decision.set(self._solve.inputs["lbx"], W=-scaled)
        self._z_max = math.inf if cfg.constraints.z_max is None else cfg.constraints.z_max
        self._plan = np.zeros(self._opt.size)  # last successful solution
        self._age = 0  # samples since the plan was computed
        self.mpcs: dict[str, KinematicMPC] = {}
        self.allocator = WeightAllocator(cfg)
        bounds = PhaseBounds(cfg.constraints, self._phase_bounds)
        bounds(docking=False)  # the search phase's until the composition says otherwise
        self.blocks: dict[str, Block | OnNumbers] = {"allocator": self.allocator, "bounds": bounds, "nmpc": self}
        self._k = 0  # the sample being solved (set by before)
        x_init = np.concatenate([cfg.initial.pose, cfg.initial.nu0])
        self.decision.set(self._guess, X=np.tile(x_init, self._n_s // N_X * self.Np))
        self.decision.set(self._plan, X=self.decision.get(self._guess, "X"))

    def _phase_bounds(self, b: AttitudeBounds) -> None:
        """Hard bounds ``b`` of the phase on every predicted sample state (collocation points inside a
        sample are free)."""
        lower = np.full(self._n_s, -math.inf)
        upper = np.full(self._n_s, math.inf)
        end = self._n_s - N_X  # the sample's end state within its block
        lower[end + 3 : end + 5] = b.roll_min, b.pitch_min
        upper[end + 2 : end + 5] = self._z_max, b.roll_max, b.pitch_max
        self.decision.set(self._solve.inputs["lbx"], X=np.tile(lower, self.Np))
        self.decision.set(self._solve.inputs["ubx"], X=np.tile(upper, self.Np))

    @staticmethod
    def pieces(cfg: RunConfig) -> list[Callable[[], object]]:
        """The allocator's: ipopt's NLP is not compiled (app.prepare)."""
        return [allocator_step]

    @property
    def sample(self) -> Sample:
        return nmpc_sample

    def carried(self) -> dict[str, NDArray[np.float64]]:
        """The allocator's trigger beyond the plant's state: the plan and its warm start stay here."""
        return dict(self.allocator.state)

    def before(self, k: int) -> None:
        """The number of sample ``k``, for the events."""
        self._k = k

    def __call__(self, x: NDArray[np.float64], p_ref: NDArray[np.float64]) -> dict[str, Any]:
        """One solve from the state ``x`` (12,) toward ``p_ref`` (3 Np,: (Np, 3) row-major): the force
        ``tau`` (6,), the velocity the plan predicts for the next sample ``nu_r``, ipopt's
        ``iterations`` and the ``solve_ms``. A failed solve reuses the last good plan, one sample
        further on each time, and raises once no plan is left."""
        k = self._k
        self.parameters.set(self._p, x=x, p_ref=p_ref)
        start = time.perf_counter()
        self._solve()
        solve_ms = (time.perf_counter() - start) * 1e3
        stats = self._solve.stats()
        iterations = stats.get("iter_count", -1)
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(self._opt)))
        if success:
            self._plan[:] = self._opt
            self._age = 0
            self._shift(self._opt)
        else:
            self._age += 1
            status = stats.get("return_status", "unknown")
            if self._age >= self.Np:
                raise RuntimeError(f"ipopt failed on {self._age} samples in a row (last: {status}); no plan left")
            self.events.append(
                Event(k, k * self.T, "nmpc_failed", f"ipopt {status}; previous plan reused (its sample {self._age})")
            )
            self._shift(self._guess.copy())  # the last good plan, shifted once more
        forces, states = self._by_sample(self._plan)
        tau = self._force_scale * forces[min(self._age, self.Nc - 1)]
        nu_next = states[min(self._age, self.Np - 1), -6:]  # the velocity at the end of that sample
        return {
            "tau": tau,
            "nu_r": nu_next.copy(),  # no dynamics loop: the velocity the plan predicts for the next sample
            "iterations": float(iterations) if iterations >= 0 else math.nan,
            "solve_ms": solve_ms,
        }

    def _by_sample(self, v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Views of a decision vector ``v``: its scaled forces (Nc, 6) and its states (Np, 12 s), by sample."""
        return self.decision.get(v, "W").reshape(self.Nc, N_TAU), self.decision.get(v, "X").reshape(self.Np, -1)

    def _shift(self, source: NDArray[np.float64]) -> None:
        """Warm start (Remark 6): ``source`` advanced by one sample, its last force and states repeated."""
        for guess, given in zip(self._by_sample(self._guess), self._by_sample(source), strict=True):
            guess[:-1], guess[-1] = given[1:], given[-1]
