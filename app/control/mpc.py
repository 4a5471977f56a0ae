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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, SolverConfig
from app.sim.buffered import BufferedFunction
from app.sim.compiled import compiled
from app.sim.model import J

# A tiny quadratic weight on the slacks keeps the soft QP strictly convex (active-set QP solvers
# need it); it is part of the problem for every solver, so all solver paths solve the same QP.
SLACK_REGULARIZATION = 1e-6
QP_SOLVERS = ("daqp", "qpoases", "osqp")
COUNTING_SOLVERS = ("qpoases", "osqp", "ipopt")  # their statistics are read after every solve
FEASIBILITY_TOL = 1e-6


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


def checkpoints(Np: int, Nc: int) -> list[int]:
    """Horizon samples (0-based columns of the prediction) that carry the state bounds."""
    return sorted(set(range(Nc)) | {Np - 1})


def increment_gains(Np: int, Nc: int) -> NDArray[np.float64]:
    """``C[i-1, l] = max(0, i - l)``: by Eq. 21, ``eta(k+i|k) = eta + T J (i nu_prev + sum_l C[i-1, l] u_l)``."""
    i = np.arange(1, Np + 1)[:, None]
    return np.maximum(0, i - np.arange(Nc)[None, :]).astype(float)


@dataclass(frozen=True)
class CondensedQP:
    """``min 1/2 x'Hx + g'x  s.t.  lbg <= A x + b <= ubg, lbx <= x <= ubx``, all symbolic in ``p``."""

    p: ca.SX
    H: ca.SX
    g: ca.SX
    A: ca.SX
    b: ca.SX


def condensed_qp(*, soft: bool, T: float, Np: int, Nc: int) -> CondensedQP:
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
    params = [eta, nu_prev, ca.vec(p_ref), Q, R]
    if not soft:
        return CondensedQP(
            p=ca.vertcat(*params),
            H=H_track + H_effort,
            g=g_track,
            A=ca.vertcat(A_roll, A_pitch, A_z),
            b=ca.vertcat(b_roll, b_pitch, b_z),
        )
    one, zero = ca.DM.ones(n, 1), ca.DM.zeros(n, 1)
    slack_cols = [
        ca.horzcat(-one, zero, zero),
        ca.horzcat(one, zero, zero),
        ca.horzcat(zero, -one, zero),
        ca.horzcat(zero, one, zero),
        ca.horzcat(zero, zero, -one),
    ]  # s_roll, s_pitch, s_z
    A_u = ca.vertcat(A_roll, A_roll, A_pitch, A_pitch, A_z)
    return CondensedQP(
        p=ca.vertcat(*params, P),
        H=ca.diagcat(P[0] * H_track + P[1] * H_effort, 2 * SLACK_REGULARIZATION * ca.DM.eye(3)),
        g=ca.vertcat(P[0] * g_track, P[2:5]),
        A=ca.horzcat(A_u, ca.vertcat(*slack_cols)),
        b=ca.vertcat(b_roll, b_roll, b_pitch, b_pitch, b_z),
    )


def _solver_options(cfg: SolverConfig) -> dict:
    opts: dict = {"error_on_fail": False}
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


def solver_function(qp: CondensedQP, cfg: SolverConfig, label: str) -> ca.Function:
    """One function ``(x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) -> x, ...`` solving ``qp`` with the
    chosen solver; the QP path also returns the largest bound violation of its solution."""
    x = ca.SX.sym("x", qp.H.shape[0])
    if cfg.name == "ipopt":
        f = 0.5 * ca.bilin(qp.H, x, x) + ca.dot(qp.g, x)
        return ca.nlpsol(
            label, "ipopt", {"x": x, "p": qp.p, "f": f, "g": ca.mtimes(qp.A, x) + qp.b}, _solver_options(cfg)
        )
    data = compiled(ca.Function(f"{label}_data", [qp.p], [ca.densify(qp.H), qp.g, ca.densify(qp.A), qp.b]))
    conic = ca.conic(
        f"{label}_qp",
        cfg.name,
        {"h": ca.DM.ones(qp.H.shape).sparsity(), "a": ca.DM.ones(qp.A.shape).sparsity()},
        _solver_options(cfg),
    )
    p, x0 = ca.MX.sym("p", qp.p.numel()), ca.MX.sym("x0", x.numel())
    lbx, ubx = ca.MX.sym("lbx", x.numel()), ca.MX.sym("ubx", x.numel())
    lbg, ubg = ca.MX.sym("lbg", qp.b.numel()), ca.MX.sym("ubg", qp.b.numel())
    H, g, A, b = data(p)
    lam_x0, lam_g0 = ca.MX.sym("lam_x0", x.numel()), ca.MX.sym("lam_g0", qp.b.numel())
    sol = conic(h=H, g=g, a=A, lba=lbg - b, uba=ubg - b, lbx=lbx, ubx=ubx, x0=x0, lam_x0=lam_x0, lam_a0=lam_g0)
    g_opt = ca.mtimes(A, sol["x"]) + b
    violation = ca.mmax(ca.vertcat(lbx - sol["x"], sol["x"] - ubx, lbg - g_opt, g_opt - ubg))
    return ca.Function(
        label,
        [x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0],
        [sol["x"], violation, sol["lam_x"], sol["lam_a"]],
        ["x0", "p", "lbx", "ubx", "lbg", "ubg", "lam_x0", "lam_g0"],
        ["x", "violation", "lam_x", "lam_g"],
    )


class KinematicMPC:
    """HMPC (``soft=False``) or the soft-constrained MPC (``soft=True``) over the prediction model.

    Parameters change per call (pose, previous velocity, references, weights, bounds), the
    problem's structure never does. Warm start: the previous solution shifted by one sample.
    """

    def __init__(self, *, soft: bool, T: float, Np: int, Nc: int, solver: SolverConfig) -> None:
        self.soft, self.Np, self.Nc = soft, Np, Nc
        self.solver_name = solver.name
        qp = condensed_qp(soft=soft, T=T, Np=Np, Nc=Nc)
        self.n_check = len(checkpoints(Np, Nc))
        self.n_x = qp.H.shape[0]
        self._solve = BufferedFunction(solver_function(qp, solver, "smpc" if soft else "hmpc"))
        self._p = self._solve.inputs["p"]
        self._x0 = self._solve.inputs["x0"]
        self._x_opt = self._solve.outputs["x"]
        self._violation = self._solve.outputs.get("violation", np.zeros(1))  # QP path only
        self._lbx, self._ubx = self._solve.inputs["lbx"], self._solve.inputs["ubx"]
        self._lbx[6 * Nc :] = 0.0  # slacks are nonnegative
        self._ubx[6 * Nc :] = math.inf
        self._lbg, self._ubg = self._solve.inputs["lbg"], self._solve.inputs["ubg"]
        self._p_ref_slice = slice(12, 12 + 3 * Np)
        self._weights_slice = slice(12 + 3 * Np, None)

    def set_input_bounds(self, u_min: tuple[float, ...], u_max: tuple[float, ...]) -> None:
        """Hard bounds on every increment of the control horizon."""
        self._lbx[: 6 * self.Nc] = np.tile(u_min, self.Nc)
        self._ubx[: 6 * self.Nc] = np.tile(u_max, self.Nc)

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
        self._lbg[:] = np.repeat(lower, n)
        self._ubg[:] = np.repeat(upper, n)

    def set_weights(self, w: Weights) -> None:
        values = [*w.Q, *w.R] + ([w.P1, w.P2, w.P3, w.P4, w.Pz] if self.soft else [])
        self._p[self._weights_slice] = values

    def solve(self, eta: NDArray[np.float64], nu_prev: NDArray[np.float64], p_ref: NDArray[np.float64]) -> MPCSolution:
        """Solve for the pose ``eta`` (6,), previous velocity ``nu_prev`` (6,) and ``p_ref`` (Np, 3)."""
        self._p[:6] = eta
        self._p[6:12] = nu_prev
        self._p[self._p_ref_slice] = p_ref.ravel()  # (Np, 3) row-major == (3, Np) column-major
        start = time.perf_counter()
        self._solve()
        solve_ms = (time.perf_counter() - start) * 1e3
        if self.solver_name in COUNTING_SOLVERS or not self._primal_feasible():
            stats = self._solve.stats()
            success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(self._x_opt)))
            status, iterations = str(stats.get("return_status", "unknown")), stats.get("iter_count", -1)
        else:
            success, status, iterations = True, "solved", -1
        u0 = self._x_opt[:6].copy()
        if success:
            self._shift_warm_start()
            self._solve.inputs["lam_x0"][:] = self._solve.outputs["lam_x"]
            self._solve.inputs["lam_g0"][:] = self._solve.outputs["lam_g"]
        else:
            self.reset_warm_start()
        return MPCSolution(
            u0=u0,
            success=success,
            status=status,
            iterations=float(iterations) if iterations >= 0 else math.nan,
            solve_ms=solve_ms,
        )

    def _primal_feasible(self) -> bool:
        """The returned point satisfies every bound (to ``FEASIBILITY_TOL``; NaN fails). For daqp, a
        dual active-set method whose iterates are primal feasible only at the optimum, this is its
        success test; it spares the solver-statistics call (about 15 us) on every solve."""
        return bool(self._violation[0] <= FEASIBILITY_TOL)

    def _shift_warm_start(self) -> None:
        """Remark 6: the rest of the previous solution is the next initial guess."""
        n_u = 6 * self.Nc
        self._x0[: n_u - 6] = self._x_opt[6:n_u]
        self._x0[n_u - 6 : n_u] = 0.0
        self._x0[n_u:] = self._x_opt[n_u:]  # the slacks cover the whole horizon: kept

    def reset_warm_start(self) -> None:
        self._x0[:] = 0.0
