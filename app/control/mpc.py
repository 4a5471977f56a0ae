"""The kinematic MPC sub-problems of the PMPC: HMPC (Eq. 27) and the soft-constrained form (Eq. 28).

Each problem is built once as a parametric CasADi problem and handed either to a QP solver
(``daqp``, ``qpoases``, ``osqp``: the fast path) or to ``ipopt`` (the paper's kind of solver,
whose iteration counts compare with the paper's), and then called through buffers every step.

State bounds are imposed at the checkpoints ``i = 1..Nc`` and ``i = Np`` only. This is exact, not
an approximation: past ``Nc`` the velocity is held, so the predicted roll, pitch and depth are
affine in ``i`` on ``[Nc, Np]`` and an affine function lies within bounds on an interval iff it does
at both ends. It shrinks the constraint set from ``3 Np`` rows to ``3 (Nc + 1)``.

Soft form (SPEC section 3): the paper's goal-programming slacks as printed reward the wrong side of
the bound; we keep its one slack per bound (``d3..d6``) with the evident intent: a nonnegative
violation slack that covers the whole horizon, ``phi <= phi_max + s_roll`` and
``phi >= phi_min - s_roll`` at every checkpoint (one slack serves both sides, as only one can be
violated), likewise for pitch and the depth bound, with cost
``P1 * tracking + P2 * input + P3 * s_roll + P4 * s_pitch + Pz * s_z``: the worst violation over
the horizon is what is penalised, and it is zero exactly when the whole horizon is within bounds.

``prediction = "ltv"`` (SPEC section 3b, beyond the paper): the poses are rolled out with ``J`` at
each predicted pose and linearised around the shifted previous solution (app.control.ltv); the
QP keeps the same HMPC / soft / exact-penalty forms and checkpoints (the affine argument above
holds only nearly, which a test measures), and adds what prices the levers LTV frees: a weighted pose cost
(``Q`` on positions, ``roll_weight`` on roll, ``heading_weight`` on pitch and heading toward the
path tangent) and soft bounds on the sway and heave speeds over the control horizon, priced in L1
by ``velocity_bound_penalty``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, Generic, TypeVar, get_args

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, Prediction, SolverConfig
from app.control.algorithm1 import next_warm_start
from app.control.arithmetic import NUMBERS
from app.control.layout import Layout
from app.control.ltv import rollout
from app.control.subproblems import success_rule
from app.sim.buffered import BufferedFunction
from app.sim.cache import cached
from app.sim.compiled import compiled
from app.sim.fresh import renewable
from app.sim.model import J

# A tiny quadratic weight on the slacks keeps the soft QP strictly convex (active-set QP solvers
# need it); it is part of the problem for every solver, so all solver paths solve the same QP.
SLACK_REGULARIZATION = 1e-6
QP_SOLVERS = ("daqp", "qpoases", "osqp")
# Largest bound violation of an accepted daqp solution. Measured over case1, case2 and their LTV
# variants: the solutions daqp reports as solved violate their bounds by at most 7e-4 (its own
# tolerances are relative), those it reports as failed by at least 1.7.
FEASIBILITY_TOL = 1e-2
PREDICTIONS = get_args(Prediction)
BOUNDED_VELOCITIES = (1, 2)  # sway v and heave w: the soft speed bounds of the LTV reading


@dataclass(frozen=True)
class MPCSolution:
    """The outcome of one solve: the first increment ``u(k|k)`` (6,) and the solve's record."""

    u0: NDArray[np.float64]
    success: bool
    status: str
    iterations: float  # NaN where the solver does not report a count (daqp, osqp)
    solve_ms: float


@dataclass(frozen=True)
class Weights:
    """Cost weights. HMPC uses ``Q`` and ``R``; the soft form also the priorities ``P1..P4, Pz``."""

    Q: tuple[float, ...]
    R: tuple[float, ...]
    P1: float = 1.0
    P2: float = 1.0
    P3: float = 1.0
    P4: float = 1.0
    Pz: float = 1.0
    roll_weight: float = 0.0  # LTV only: quadratic weight on the predicted roll
    heading_weight: float = 0.0  # LTV only: pitch and heading toward the path tangent
    velocity_penalty: float = 0.0  # LTV only: L1 price of sway/heave beyond their soft bounds


def qp_parameters(*, soft: bool, prediction: str, Np: int, Nc: int) -> Layout:
    """The parameter vector of a kinematic MPC's QP: the pose, the previous velocity, ``p_ref``
    (3 Np,: (Np, 3) row-major), ``Q``, ``R``, the soft form's ``P1..P4, Pz``; under LTV also the
    increments it is linearised around (``nominal``), the LTV weights and the water's velocity."""
    sizes = {"eta": 6, "nu_prev": 6, "p_ref": 3 * Np, "Q": 3, "R": 6, **({"P": 5} if soft else {})}
    if prediction == "ltv":
        sizes.update(nominal=6 * Nc, roll_weight=1, heading_weight=1, velocity_penalty=1, water=3)
    return Layout(sizes)


def checkpoints(Np: int, Nc: int) -> list[int]:
    """Horizon samples (0-based columns of the prediction) that carry the state bounds."""
    return sorted(set(range(Nc)) | {Np - 1})


def increment_gains(Np: int, Nc: int) -> NDArray[np.float64]:
    """``C[i-1, l] = max(0, i - l)``: by Eq. 21, ``eta(k+i|k) = eta + T J (i nu_prev + sum_l C[i-1, l] u_l)``."""
    i = np.arange(1, Np + 1)[:, None]
    gains: NDArray[np.float64] = np.maximum(0, i - np.arange(Nc)[None, :]).astype(float)
    return gains


Sym = TypeVar("Sym", ca.SX, ca.MX)


@dataclass(frozen=True)
class CondensedQP(Generic[Sym]):
    """``min 1/2 x'Hx + g'x  s.t.  lbg <= A x + b <= ubg, lbx <= x <= ubx``, all symbolic in ``p``
    (SX for the frozen-J reading, MX for the LTV one)."""

    p: Sym
    H: Sym
    g: Sym
    A: Sym
    b: Sym
    rows_per_state: int  # constraint rows per bounded state (roll, pitch, depth)


def soft_state_slacks(n: int) -> ca.DM:
    """Columns of the slacks ``s_roll, s_pitch, s_z`` in the soft form's state rows (roll upper,
    roll lower, pitch upper, pitch lower, depth upper; ``n`` rows each): one slack serves both sides."""
    one, zero = ca.DM.ones(n, 1), ca.DM.zeros(n, 1)
    return ca.vertcat(
        ca.horzcat(-one, zero, zero),
        ca.horzcat(one, zero, zero),
        ca.horzcat(zero, -one, zero),
        ca.horzcat(zero, one, zero),
        ca.horzcat(zero, zero, -one),
    )


def condensed_qp(*, soft: bool, T: float, Np: int, Nc: int) -> CondensedQP[ca.SX]:
    """Eq. 27 (``soft=False``) or the soft form (``soft=True``) written in closed form.

    With ``J`` frozen, the stacked prediction is affine in the increments (Eq. 21), so the
    tracking Hessian is ``2 T^2 kron(C'C, J1' Q J1)`` with the constant ``C`` of
    :func:`increment_gains`: a few hundred operations per step instead of differentiating the
    rolled-out prediction. ``x = [vec(U); slacks]``, ``U = [u(k|k) .. u(k+Nc-1|k)]``.
    """
    eta, nu_prev = ca.SX.sym("eta", 6), ca.SX.sym("nu_prev", 6)
    p_ref = ca.SX.sym("p_ref", 3, Np)
    Q, R = ca.SX.sym("Q", 3), ca.SX.sym("R", 6)
    P = ca.SX.sym("P", 5)  # soft form only: P1, P2, P3 (roll), P4 (pitch), Pz (depth)
    Jk = J(eta)
    J1 = Jk[:3, :3]
    C = increment_gains(Np, Nc)
    G = C.T @ C
    steps = np.arange(1, Np + 1)

    # tracking: sum_i ||a_i + T J1 sum_l C_il u_l||_Q^2 with a_i = p0 + i T J1 nu_lin - p_d(k+i)
    Qt = ca.mtimes([J1.T, ca.diag(Q), J1])
    v_lin = ca.mtimes(J1, nu_prev[:3])
    r = eta[:3] @ ca.DM(C.sum(axis=0)).T + T * v_lin @ ca.DM(steps @ C).T - ca.mtimes(p_ref, ca.DM(C))  # (3, Nc)
    g_track = ca.vec(ca.vertcat(2 * T * ca.mtimes(J1.T, ca.diag(Q) @ r), ca.SX.zeros(3, Nc)))
    H_track = ca.kron(ca.DM(G), ca.diagcat(2 * T**2 * Qt, ca.SX.zeros(3, 3)))
    H_effort = ca.kron(ca.DM.eye(Nc), ca.diag(2 * R))

    # bounded states at the checkpoints: eta_r(k+i) = eta_r + i T (J nu_prev)_r + T sum_l C_il (J u_l)_r
    columns = checkpoints(Np, Nc)
    n = len(columns)
    Jnu = ca.mtimes(Jk, nu_prev)

    def rows(state: int) -> tuple[ca.SX, ca.SX]:
        A = ca.vertcat(*[ca.horzcat(*[T * C[c, l] * Jk[state, :] for l in range(Nc)]) for c in columns])
        b = ca.vertcat(*[eta[state] + (c + 1) * T * Jnu[state] for c in columns])
        return A, b

    (A_roll, b_roll), (A_pitch, b_pitch), (A_z, b_z) = rows(3), rows(4), rows(2)
    given = {"eta": eta, "nu_prev": nu_prev, "p_ref": ca.vec(p_ref), "Q": Q, "R": R, "P": P}
    p = qp_parameters(soft=soft, prediction="frozen-J", Np=Np, Nc=Nc).join(given)
    if not soft:
        return CondensedQP(
            p=p,
            H=H_track + H_effort,
            g=g_track,
            A=ca.vertcat(A_roll, A_pitch, A_z),
            b=ca.vertcat(b_roll, b_pitch, b_z),
            rows_per_state=n,
        )
    A_u = ca.vertcat(A_roll, A_roll, A_pitch, A_pitch, A_z)
    return CondensedQP(
        p=p,
        H=ca.diagcat(P[0] * H_track + P[1] * H_effort, 2 * SLACK_REGULARIZATION * ca.DM.eye(3)),
        g=ca.vertcat(P[0] * g_track, P[2:5]),
        A=ca.horzcat(A_u, soft_state_slacks(n)),
        b=ca.vertcat(b_roll, b_roll, b_pitch, b_pitch, b_z),
        rows_per_state=n,
    )


def ltv_qp(*, soft: bool, T: float, Np: int, Nc: int) -> CondensedQP[ca.MX]:
    """The LTV reading (SPEC section 3b) of Eq. 27 (``soft=False``) or the soft form, in MX: the cost
    ``sum_i ||eta(k+i|k) - target_i||^2_W`` over the linearised poses (app.control.ltv; ``W = diag(Q,
    roll_weight, heading_weight, heading_weight)``) plus Eq. 27's input cost, scaled by ``P1``, ``P2``
    in the soft form (Eq. 28); roll, pitch and depth bounded at the frozen form's checkpoints (nearly
    exact here, see the module's note), sway and heave softly bounded over the control horizon.
    ``x = [vec(U); state slacks (soft form); speed slacks s_v, s_w]``, ``p`` as :func:`qp_parameters`.
    """
    eta, nu_prev = ca.MX.sym("eta", 6), ca.MX.sym("nu_prev", 6)
    p_ref = ca.MX.sym("p_ref", 3, Np)
    Q, R = ca.MX.sym("Q", 3), ca.MX.sym("R", 6)
    P = ca.MX.sym("P", 5)
    U_bar = ca.MX.sym("Ubar", 6 * Nc)
    roll_weight, heading_weight, velocity_penalty = (
        ca.MX.sym("roll_weight"),
        ca.MX.sym("heading_weight"),
        ca.MX.sym("vp"),
    )
    water = ca.MX.sym("water", 3)  # the current the heading target allows for (NED, m/s; zero: the path tangent)
    n_u = 6 * Nc

    W = ca.vertcat(Q, roll_weight, heading_weight, heading_weight)
    out = rollout(eta, nu_prev, U_bar, p_ref, W, T, Np, Nc, drift=T * water)
    H_track, g_track = out.H, out.g
    H_effort = ca.diag(ca.repmat(2 * R, Nc, 1))

    bounded = checkpoints(Np, Nc)  # the samples whose z, roll and pitch are bounded
    n = len(bounded)

    def rows(state: int) -> tuple[ca.MX, ca.MX]:
        """Rows (n, 6 Nc) and offsets (n,) of one bounded state; 0: z, 1: roll, 2: pitch."""
        return ca.reshape(out.rows[state, :], n_u, Np).T[bounded, :], out.offsets[state, bounded].T

    (A_roll, b_roll), (A_pitch, b_pitch), (A_z, b_z) = rows(1), rows(2), rows(0)
    # speeds over the control horizon: nu_i[a] = nu_prev[a] + sum_{l <= i} u_l[a], exact
    lower_tri = np.tril(np.ones((Nc, Nc)))
    A_speed = [ca.DM(np.kron(lower_tri, np.eye(6)[a])) for a in BOUNDED_VELOCITIES]
    b_speed = [ca.repmat(nu_prev[a], Nc, 1) for a in BOUNDED_VELOCITIES]
    n_vs = Nc * len(BOUNDED_VELOCITIES)
    eye, zero = ca.DM.eye(Nc), ca.DM.zeros(Nc, Nc)
    speed_slacks = ca.vertcat(  # rows: v upper, v lower, w upper, w lower
        ca.horzcat(-eye, zero), ca.horzcat(eye, zero), ca.horzcat(zero, -eye), ca.horzcat(zero, eye)
    )
    A_speed_rows = ca.vertcat(A_speed[0], A_speed[0], A_speed[1], A_speed[1])
    b_speed_rows = ca.vertcat(b_speed[0], b_speed[0], b_speed[1], b_speed[1])
    given = {"eta": eta, "nu_prev": nu_prev, "p_ref": ca.vec(p_ref), "Q": Q, "R": R, "P": P, "nominal": U_bar}
    given.update(roll_weight=roll_weight, heading_weight=heading_weight, velocity_penalty=velocity_penalty, water=water)
    p = qp_parameters(soft=soft, prediction="ltv", Np=Np, Nc=Nc).join(given)
    reg = 2 * SLACK_REGULARIZATION
    if not soft:
        n_rows = 3 * n
        return CondensedQP(
            p=p,
            H=ca.diagcat(H_track + H_effort, reg * ca.DM.eye(n_vs)),
            g=ca.vertcat(g_track, ca.repmat(velocity_penalty, n_vs, 1)),
            A=ca.vertcat(
                ca.horzcat(ca.vertcat(A_roll, A_pitch, A_z), ca.DM.zeros(n_rows, n_vs)),
                ca.horzcat(A_speed_rows, speed_slacks),
            ),
            b=ca.vertcat(b_roll, b_pitch, b_z, b_speed_rows),
            rows_per_state=n,
        )
    A_states = ca.vertcat(A_roll, A_roll, A_pitch, A_pitch, A_z)
    return CondensedQP(
        p=p,
        H=ca.diagcat(P[0] * H_track + P[1] * H_effort, reg * ca.DM.eye(3 + n_vs)),
        g=ca.vertcat(P[0] * g_track, P[2:5], ca.repmat(velocity_penalty, n_vs, 1)),
        A=ca.vertcat(
            ca.horzcat(A_states, soft_state_slacks(n), ca.DM.zeros(5 * n, n_vs)),
            ca.horzcat(A_speed_rows, ca.DM.zeros(4 * Nc, 3), speed_slacks),
        ),
        b=ca.vertcat(b_roll, b_roll, b_pitch, b_pitch, b_z, b_speed_rows),
        rows_per_state=n,
    )


def _solver_options(cfg: SolverConfig) -> dict[str, Any]:
    opts: dict[str, Any] = {"error_on_fail": False}
    if cfg.name == "ipopt":
        opts.update(
            {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": cfg.tol, "max_iter": cfg.max_iter}}
        )
    elif cfg.name == "qpoases":
        opts.update({"printLevel": "none", "nWSR": cfg.max_iter})
    elif cfg.name == "osqp":
        opts.update(
            {
                "osqp": {
                    "verbose": False,
                    "polish": True,
                    "eps_abs": 1e-7,
                    "eps_rel": 1e-7,
                    "max_iter": max(cfg.max_iter, 20000),
                }
            }
        )
    elif cfg.name == "daqp":
        opts.update({"daqp": {"iter_limit": cfg.max_iter}})
    else:
        raise ValueError(f"unknown solver {cfg.name!r}; choose one of {QP_SOLVERS + ('ipopt',)}")
    return opts


def solver_function(qp: CondensedQP[Sym], cfg: SolverConfig, label: str) -> ca.Function:
    """One function ``(x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) -> x, ...`` solving ``qp`` with the
    chosen solver; the QP path also returns the largest bound violation of its solution. Renewable
    (app.sim.fresh): each run evaluates its own solver."""
    if cfg.name == "ipopt":  # the QP posed to ipopt as an NLP, symbolic (SX, or MX under LTV)
        x = type(qp.p).sym("x", qp.H.shape[0])
        f = 0.5 * ca.bilin(qp.H, x, x) + ca.dot(qp.g, x)
        nlp = {"x": x, "p": qp.p, "f": f, "g": ca.mtimes(qp.A, x) + qp.b}
        return renewable(ca.nlpsol(label, "ipopt", nlp, _solver_options(cfg)))
    data = compiled(ca.Function(f"{label}_data", [qp.p], [ca.densify(qp.H), qp.g, ca.densify(qp.A), qp.b]))
    sparsity = {"h": ca.DM.ones(qp.H.shape).sparsity(), "a": ca.DM.ones(qp.A.shape).sparsity()}
    sizes = (qp.p.numel(), qp.H.shape[0], qp.b.numel())
    conic = partial(ca.conic, f"{label}_qp", cfg.name, sparsity, _solver_options(cfg))
    build = partial(_qp_function, label, data, sizes, conic)
    return renewable(build(), build)


def _qp_function(
    label: str, data: ca.Function, sizes: tuple[int, int, int], conic: Callable[[], ca.Function]
) -> ca.Function:
    """:func:`solver_function` of a QP: its data ``data`` (``p -> H, g, A, b``, dense) of ``sizes``
    ``(n_p, n_x, n_g)``, handed to a new solver ``conic()``."""
    n_p, n_x, n_g = sizes
    p, x0 = ca.MX.sym("p", n_p), ca.MX.sym("x0", n_x)
    lbx, ubx = ca.MX.sym("lbx", n_x), ca.MX.sym("ubx", n_x)
    lbg, ubg = ca.MX.sym("lbg", n_g), ca.MX.sym("ubg", n_g)
    H, g, A, b = data(p)
    lam_x0, lam_g0 = ca.MX.sym("lam_x0", n_x), ca.MX.sym("lam_g0", n_g)
    sol = conic()(h=H, g=g, a=A, lba=lbg - b, uba=ubg - b, lbx=lbx, ubx=ubx, x0=x0, lam_x0=lam_x0, lam_a0=lam_g0)
    g_opt = ca.mtimes(A, sol["x"]) + b
    violation = ca.mmax(ca.vertcat(lbx - sol["x"], sol["x"] - ubx, lbg - g_opt, g_opt - ubg))
    return ca.Function(
        label,
        [x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0],
        [sol["x"], violation, sol["lam_x"], sol["lam_a"]],
        ["x0", "p", "lbx", "ubx", "lbg", "ubg", "lam_x0", "lam_g0"],
        ["x", "violation", "lam_x", "lam_g"],
    )


@cached
def kinematic_solver(
    prediction: str, soft: bool, T: float, Np: int, Nc: int, solver: SolverConfig
) -> tuple[ca.Function, int]:
    """The solver function of one kinematic MPC and its rows per bounded state; kept in the process's
    cache (app.sim.cache) for each shape (a function serves any number of buffers, each with its
    own memory)."""
    label = "smpc" if soft else "hmpc"
    if prediction == "frozen-J":
        frozen = condensed_qp(soft=soft, T=T, Np=Np, Nc=Nc)
        return solver_function(frozen, solver, label), frozen.rows_per_state
    if prediction == "ltv":
        ltv = ltv_qp(soft=soft, T=T, Np=Np, Nc=Nc)
        return solver_function(ltv, solver, f"{label}_ltv"), ltv.rows_per_state
    raise ValueError(f"unknown prediction {prediction!r}; choose one of {PREDICTIONS}")


class KinematicMPC:
    """HMPC (``soft=False``) or the soft-constrained MPC (``soft=True``) over the prediction model.

    Parameters change per call (pose, previous velocity, references, weights, bounds), the
    problem's structure never does. Warm start: the previous solution shifted by one sample.
    """

    def __init__(
        self, *, soft: bool, T: float, Np: int, Nc: int, solver: SolverConfig, prediction: str = "frozen-J"
    ) -> None:
        self.soft, self.Np, self.Nc = soft, Np, Nc
        self.solver_name = solver.name
        self.prediction = prediction
        fn, self.n_check = kinematic_solver(prediction, soft, T, Np, Nc, solver)
        self.n_x = fn.nnz_in("x0")
        self._solve = BufferedFunction(fn)
        self._p = self._solve.inputs["p"]
        self._x0 = self._solve.inputs["x0"]
        self._x_opt = self._solve.outputs["x"]
        self._violation = self._solve.outputs.get("violation", np.zeros(1))  # QP path only
        self._lbx, self._ubx = self._solve.inputs["lbx"], self._solve.inputs["ubx"]
        self._lbg, self._ubg = self._solve.inputs["lbg"], self._solve.inputs["ubg"]
        self.parameters = qp_parameters(soft=soft, prediction=prediction, Np=Np, Nc=Nc)  # of ``p``
        self.decision = Layout({"U": 6 * Nc, "slacks": self.n_x - 6 * Nc})  # of ``x``: increments, then slacks
        n_state_rows = (5 if soft else 3) * self.n_check  # of ``g``: the bounded states, then (LTV) the speeds
        self.rows = Layout({"states": n_state_rows, "speeds": self._lbg.size - n_state_rows})
        self.decision.set(self._lbx, slacks=0.0)  # slacks are nonnegative
        self.decision.set(self._ubx, slacks=math.inf)
        self.set_speed_bounds(None, None)

    def set_input_bounds(self, u_min: tuple[float, ...], u_max: tuple[float, ...]) -> None:
        """Hard bounds on every increment of the control horizon."""
        self.decision.set(self._lbx, U=np.tile(u_min, self.Nc))
        self.decision.set(self._ubx, U=np.tile(u_max, self.Nc))

    def set_state_bounds(self, attitude: AttitudeBounds, z_max: float | None) -> None:
        """Roll, pitch and depth bounds over the whole horizon (hard, or softened by slacks)."""
        n, inf = self.n_check, math.inf
        z_up = inf if z_max is None else z_max
        if self.soft:
            lower = [-inf, attitude.roll_min, -inf, attitude.pitch_min, -inf]
            upper = [attitude.roll_max, inf, attitude.pitch_max, inf, z_up]
        else:
            lower = [attitude.roll_min, attitude.pitch_min, -inf]
            upper = [attitude.roll_max, attitude.pitch_max, z_up]
        self.rows.set(self._lbg, states=np.repeat(lower, n))
        self.rows.set(self._ubg, states=np.repeat(upper, n))

    def set_speed_bounds(self, sway_max: float | None, heave_max: float | None) -> None:
        """LTV only: soft bounds ``|v| <= sway_max``, ``|w| <= heave_max`` (m/s; None: no bound)."""
        if self.prediction != "ltv":
            return
        inf, Nc = math.inf, self.Nc
        v, w = (inf if bound is None else bound for bound in (sway_max, heave_max))
        self.rows.set(self._lbg, speeds=np.repeat([-inf, -v, -inf, -w], Nc))  # v upper, v lower, w upper, w lower
        self.rows.set(self._ubg, speeds=np.repeat([v, inf, w, inf], Nc))

    def set_water(self, current: tuple[float, float, float]) -> None:
        """LTV only: the water's velocity (NED, m/s) the heading target allows for (zero: the path tangent)."""
        if self.prediction == "ltv":
            self.parameters.set(self._p, water=current)

    def set_weights(self, w: Weights) -> None:
        """The cost weights of Eq. 27 (and Eq. 28's priorities in the soft form; LTV's levers)."""
        self.parameters.set(self._p, Q=w.Q, R=w.R)
        if self.soft:
            self.parameters.set(self._p, P=[w.P1, w.P2, w.P3, w.P4, w.Pz])
        if self.prediction == "ltv":
            self.parameters.set(
                self._p, roll_weight=w.roll_weight, heading_weight=w.heading_weight, velocity_penalty=w.velocity_penalty
            )

    @property
    def n_p(self) -> int:
        return self._p.size

    @property
    def n_g(self) -> int:
        return self._lbg.size

    @property
    def solver(self) -> BufferedFunction:
        """The solver function and its buffers (app.control.fused calls the same function)."""
        return self._solve

    @property
    def arrays(self) -> dict[str, NDArray[np.float64]]:
        """The parameter and bound arrays, edited in place by the ``set_*`` methods."""
        return {"p": self._p, "lbx": self._lbx, "ubx": self._ubx, "lbg": self._lbg, "ubg": self._ubg}

    @property
    def warm_start(self) -> dict[str, NDArray[np.float64]]:
        """Primal and dual warm start of the next solve (Remark 6)."""
        inputs = self._solve.inputs
        return {"x0": self._x0, "lam_x0": inputs["lam_x0"], "lam_g0": inputs["lam_g0"]}

    @property
    def nominal(self) -> NDArray[np.float64]:
        """The increments the LTV prediction is linearised around: the shifted previous solution."""
        return self._x0[self.decision.parts["U"].slice]

    def fill_parameters(self, p: Any, eta: Any, nu_prev: Any, p_ref: Any, nominal: Any, water: Any = None) -> Any:
        """``p`` (the parameter vector: this problem's array, written in place, or a symbol, of which
        a copy is returned) with the sample's pose, previous velocity, ``p_ref`` (3 Np,: (Np, 3)
        row-major) and, under LTV, the increments the prediction is linearised around and, unless
        None, the current ``water`` its heading target allows for (the navigation's estimate); the
        weights stay as :meth:`set_weights` left them."""
        self.parameters.set(p, eta=eta, nu_prev=nu_prev, p_ref=p_ref)
        if self.prediction == "ltv":
            self.parameters.set(p, nominal=nominal)
            if water is not None:
                self.parameters.set(p, water=water)
        return p

    def evaluate(
        self,
        eta: NDArray[np.float64],
        nu_prev: NDArray[np.float64],
        p_ref: NDArray[np.float64],
        nominal: Any,
        water: NDArray[np.float64] | None = None,
    ) -> tuple[bool, str, float, float]:
        """One solve from the current warm start, which it leaves as it is: ``(success, status,
        iterations, solve_ms)``; the point and multipliers are in :attr:`solution`. ``p_ref`` (3 Np,)."""
        self.fill_parameters(self._p, eta, nu_prev, p_ref, nominal, water)
        start = time.perf_counter()
        self._solve()
        solve_ms = (time.perf_counter() - start) * 1e3
        if success_rule(self.solver_name) == "statistics":
            stats = self._solve.stats()
            success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(self._x_opt)))
            status, iterations = str(stats.get("return_status", "unknown")), stats.get("iter_count", -1)
        else:
            success = bool(feasible(self._violation[0]))
            status, iterations = ("solved" if success else "infeasible"), -1
        return success, status, float(iterations) if iterations >= 0 else math.nan, solve_ms

    @property
    def solution(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The point and multipliers of the last solve (the solver's output buffers)."""
        outputs = self._solve.outputs
        return self._x_opt, outputs["lam_x"], outputs["lam_g"]

    def solve(
        self,
        eta: NDArray[np.float64],
        nu_prev: NDArray[np.float64],
        p_ref: NDArray[np.float64],
        nominal: NDArray[np.float64] | None = None,
    ) -> MPCSolution:
        """One solve outside a run (the benchmarks, the tests: a run's composition warm starts from
        its carried state) for the pose ``eta`` (6,), previous velocity ``nu_prev`` (6,) and ``p_ref``
        (Np, 3), warm starting the next as a run does (Remark 6). LTV only: ``nominal`` (6 Nc,), the
        increments the prediction is linearised around (default: this problem's shifted warm start)."""
        success, status, iterations, solve_ms = self.evaluate(
            eta, nu_prev, p_ref.ravel(), self.nominal if nominal is None else nominal
        )
        u0 = self._x_opt[:6].copy()
        warm = self.warm_start
        x, lam_x, lam_g = self.solution
        for name, value in zip(warm, next_warm_start(NUMBERS, success, x, lam_x, lam_g, warm, 6 * self.Nc)):
            warm[name][:] = np.asarray(value).ravel()
        return MPCSolution(u0=u0, success=success, status=status, iterations=iterations, solve_ms=solve_ms)


def feasible(violation: Any) -> Any:
    """daqp's success test, on a number or in a graph: the returned point satisfies every bound to
    ``FEASIBILITY_TOL`` (NaN fails). daqp is a dual active-set method, primal feasible only at its
    optimum; the test spares the solver-statistics call (about 15 us) on every solve."""
    return violation <= FEASIBILITY_TOL
