"""The LTV prediction (SPEC section 3b): against finite differences of the nonlinear rollout, against
the frozen-J QP where the two readings coincide, and its QP against ipopt."""

import math

import casadi as ca
import numpy as np
import pytest

from app.config.loader import load_config
from app.config.schema import AttitudeBounds, SolverConfig, SolverName
from app.control import algorithm1
from app.control.algorithm1 import Solve
from app.control.arithmetic import Numbers
from app.control.ltv import angular_columns, rollout
from app.control.mpc import KinematicMPC, Weights, checkpoints, condensed_qp, ltv_qp
from app.control.subproblems import PMPC_CHAIN
from app.sim.model import J
from app.sim.trajectory import run_reference
from tests.control.prediction import prediction_function

T, Np, Nc = 0.01, 35, 3
J_numeric = ca.Function("J", [s := ca.SX.sym("eta", 6)], [J(s)])
rng = np.random.default_rng(7)


def linearisation_function(T: float, Np: int, Nc: int) -> ca.Function:
    """``(eta, nu_prev, Ubar (6, Nc)) -> (poses (6, Np), S (6 Np, 6 Nc))``, the
    predicted poses at ``Ubar`` and their sensitivities, sample-major rows."""
    eta, nu_prev, U_bar = ca.MX.sym("eta", 6), ca.MX.sym("nu_prev", 6), ca.MX.sym("Ubar", 6, Nc)
    out = rollout(eta, nu_prev, ca.vec(U_bar), ca.MX.zeros(3, Np), ca.MX.zeros(6), T, Np, Nc)
    scatter = np.zeros((3 * Nc, 6 * Nc))
    scatter[np.arange(3 * Nc), angular_columns(Nc)] = 1.0
    S = ca.vertcat(
        *[ca.vertcat(sp, ca.mtimes(sa, ca.DM(scatter))) for sp, sa in zip(out.S_pos, out.S_ang, strict=True)]
    )
    return ca.Function("ltv_linearisation", [eta, nu_prev, U_bar], [out.poses, S])


def nonlinear_rollout(eta, nu_prev, U):
    """Eq. 1 sampled as in Eq. 21, with J at each predicted pose: poses (6, Np)."""
    poses, pose = [], np.array(eta, dtype=float)
    for i in range(Np):
        nu = nu_prev + U[:, : min(i, Nc - 1) + 1].sum(axis=1)
        pose = pose + T * np.asarray(J_numeric(pose)) @ nu
        poses.append(pose)
    return np.array(poses).T


def random_state():
    eta = np.r_[rng.normal(0, 3, 3), rng.uniform(-0.4, 0.4, 2), rng.uniform(-3, 3)]
    nu_prev = np.r_[rng.uniform(-2, 10), rng.normal(0, 1, 2), rng.normal(0, 1, 3)]
    return eta, nu_prev, rng.normal(0, 0.2, (6, Nc))


@pytest.mark.parametrize("trial", range(4))
def test_linearisation_matches_finite_differences_of_the_rollout(trial):
    eta, nu_prev, U_bar = random_state()
    poses, S = (np.asarray(v) for v in linearisation_function(T, Np, Nc)(eta, nu_prev, U_bar))
    assert np.abs(poses - nonlinear_rollout(eta, nu_prev, U_bar)).max() < 1e-12
    h, worst = 1e-6, 0.0
    for column in range(6 * Nc):
        dU = np.zeros(6 * Nc)
        dU[column] = h
        dU = dU.reshape(Nc, 6).T  # vec(U) is column-major: increment l is entries 6l .. 6l + 5
        fd = (nonlinear_rollout(eta, nu_prev, U_bar + dU) - nonlinear_rollout(eta, nu_prev, U_bar - dU)) / (2 * h)
        worst = max(worst, np.abs(fd.T.ravel() - S[:, column]).max())
    assert worst < 1e-6, f"sensitivity differs from central differences by {worst:.2e}"


def test_angular_increments_move_the_predicted_positions_only_under_ltv():
    eta, nu_prev, U_bar = random_state()
    nu_prev[3:] = 0.0
    _, S = (np.asarray(v) for v in linearisation_function(T, Np, Nc)(eta, nu_prev, U_bar))
    yaw_column = 5  # r of u(k|k)
    last_position = slice(6 * (Np - 1), 6 * (Np - 1) + 3)
    assert np.linalg.norm(S[last_position, yaw_column]) > 1e-3, "LTV: a yaw increment must turn the path"
    frozen = np.asarray(prediction_function(T, Np, Nc)(eta, nu_prev, U_bar + np.eye(6)[:, [yaw_column]] * 1e-3))
    base = np.asarray(prediction_function(T, Np, Nc)(eta, nu_prev, U_bar))
    assert np.abs(frozen[:3] - base[:3]).max() < 1e-12, "frozen J: a yaw increment never moves a position"


@pytest.mark.parametrize("soft", [False, True], ids=["hmpc", "smpc"])
def test_ltv_with_the_velocity_held_at_rest_equals_the_frozen_qp(soft):
    """At rest (``nu_prev = 0``) around ``Ubar = 0`` the nominal poses stand still, so ``J`` is
    constant along them and ``d(J nu)/d eta = 0``: the LTV QP is the frozen one (Eq. 21)."""
    eta = np.r_[1.0, -2.0, -3.0, 0.1, -0.2, 0.7]
    p_ref = rng.normal(0, 1, (3, Np))
    Q, R, P = [1.0, 2.0, 3.0], [1.0] * 6, [100.0, 0.001, 1.0, 1.0, 1e4]
    p_common = np.r_[eta, np.zeros(6), p_ref.ravel(order="F"), Q, R, P if soft else []]
    data = {}
    for name, qp, p in (
        ("frozen", condensed_qp(soft=soft, T=T, Np=Np, Nc=Nc), p_common),
        ("ltv", ltv_qp(soft=soft, T=T, Np=Np, Nc=Nc), np.r_[p_common, np.zeros(6 * Nc), 0.0, 0.0, 0.0, np.zeros(3)]),
    ):
        f = ca.Function(name, [qp.p], [ca.densify(qp.H), qp.g, ca.densify(qp.A), qp.b])
        data[name] = [np.asarray(v) for v in f(p)]
    n_u = 6 * Nc
    H_f, g_f, A_f, b_f = data["frozen"]
    H_l, g_l, A_l, b_l = data["ltv"]
    assert np.abs(H_f[:n_u, :n_u] - H_l[:n_u, :n_u]).max() < 1e-9 * np.abs(H_f).max()
    assert np.abs(g_f[:n_u] - g_l[:n_u]).max() < 1e-9 * max(1.0, np.abs(g_f).max())
    # both bound roll, pitch and depth at the same checkpoints, in the same row order
    n_rows = (5 if soft else 3) * len(checkpoints(Np, Nc))
    assert np.abs(A_f[:, :n_u] - A_l[:n_rows, :n_u]).max() < 1e-12
    assert np.abs(b_f - b_l[:n_rows]).max() < 1e-12


def test_the_water_reference_turns_the_heading_target_into_the_current():
    """``pmpc.heading_reference = water``: on a path along +y with the nose on it, a current flowing
    to +x moves the heading target upstream by the water triangle, so the cost's gradient asks for
    a positive yaw rate (psi from x toward y); with no current the nose is on target, no gradient."""
    eta = np.r_[0.0, 0.0, -1.0, 0.0, 0.0, math.pi / 2]
    p_ref = np.array([[0.0, 1.5 * T * (i + 1), -1.0] for i in range(Np)]).T  # 1.5 m/s along +y
    qp = ltv_qp(soft=False, T=T, Np=Np, Nc=Nc)
    f = ca.Function("g", [qp.p], [qp.g])
    nu_prev = [1.5, 0.0, 0.0, 0.0, 0.0, 0.0]  # surging along the path; Q = 0: only the attitude is priced
    p_common = np.r_[eta, nu_prev, p_ref.ravel(order="F"), [0.0] * 3, [1.0] * 6]
    nominal = np.zeros(6 * Nc)
    yaw = [6 * j + 5 for j in range(Nc)]
    still, current = (
        np.asarray(f(np.r_[p_common, nominal, 0.0, 1.0, 0.0, water])).ravel() for water in ([0.0] * 3, [0.2, 0, 0])
    )
    assert np.abs(still[yaw]).max() < 1e-12, f"on the tangent: yaw gradient {still[yaw]}"
    assert (current[yaw] < 0).all(), f"a current to +x: the target is upstream, yaw gradient {current[yaw]}"


def _ltv_mpc(soft: bool, solver: SolverName, tol: float = 1e-8) -> KinematicMPC:
    p = load_config("case1-ltv").pmpc
    mpc = KinematicMPC(soft=soft, T=T, Np=Np, Nc=Nc, solver=SolverConfig(name=solver, tol=tol), prediction="ltv")
    mpc.set_input_bounds(p.u_min, p.u_max)
    mpc.set_state_bounds(AttitudeBounds(-math.pi / 18, math.pi / 18, -math.pi / 9, math.pi / 9), 0.0)
    mpc.set_speed_bounds(p.sway_max, p.heave_max)
    mpc.set_weights(
        Weights(
            Q=p.Q,
            R=p.R,
            P1=p.P1,
            P2=p.P2,
            P3=p.P3,
            P4=p.P4,
            Pz=p.infeasible_penalty,
            roll_weight=1.0,
            heading_weight=0.5,
            velocity_penalty=p.velocity_bound_penalty,
        )
    )
    return mpc


@pytest.mark.parametrize("soft", [False, True], ids=["hmpc", "smpc"])
@pytest.mark.parametrize("solver", ["daqp", "qpoases"])
def test_ltv_qp_path_agrees_with_ipopt(soft, solver):
    cfg = load_config("case1-ltv")
    ref = run_reference(cfg)
    fast, reference = _ltv_mpc(soft, solver), _ltv_mpc(soft, "ipopt", tol=1e-12)
    worst = 0.0
    for k in (0, 50, 400):
        eta = np.r_[ref[k] + [0.3, -0.2, -0.1], 0.02, 0.05, -0.01 * k]
        nu_prev = np.array([9.0, 0.4, -0.5, 0.05, 0.02, -0.9])
        nominal = rng.normal(0, 0.05, 6 * Nc)
        p_ref = ref[k + 1 : k + 1 + Np]
        a, b = fast.solve(eta, nu_prev, p_ref, nominal), reference.solve(eta, nu_prev, p_ref, nominal)
        assert a.success and b.success, f"{solver}: {a.status}, ipopt: {b.status}"
        worst = max(worst, np.abs(a.u0 - b.u0).max())
    assert worst < 1e-4, f"{solver} and ipopt first increments differ by {worst:.2e}"


class _ScriptedSolves(Numbers):
    """An evaluation whose sub-problems answer with a fixed success (for the fallback chain)."""

    def __init__(self, success: dict[str, bool]) -> None:
        super().__init__()
        self.success = success
        self.nominals: dict[str, object] = {}

    def solve(self, name, ran, eta, nu_prev, p_ref, nominal, water):
        if not ran:
            return Solve(self.zeros(6 * Nc), self.zeros(6 * Nc), self.zeros(1), False, 0.0, 0.0, self.zeros(6))
        self.nominals[name] = nominal
        return Solve(
            np.full(6 * Nc, 0.1), np.zeros(6 * Nc), np.zeros(1), self.success[name], 0.01, 3.0, np.full(6, 0.1)
        )

    def call(self, name, **inputs):
        raise AssertionError(f"the fallback chain calls no component ({name})")

    def where(self, condition, changes):
        return changes() if condition else {}


def _hard_chain(success: dict[str, bool]) -> tuple[algorithm1.Kinematics, _ScriptedSolves]:
    ev = _ScriptedSolves(success)
    state = {"x": np.zeros(12), "nu_prev": np.zeros(6)}
    for row in PMPC_CHAIN.hard:
        state.update(row.carried({"x0": np.full(6 * Nc, 0.5), "lam_x0": np.zeros(6 * Nc), "lam_g0": np.zeros(1)}))
    shapes = algorithm1.Shapes(PMPC_CHAIN, n_u=dict.fromkeys(PMPC_CHAIN.by_name, 6 * Nc), T=T, observer=False)
    seen = algorithm1.Seen(state["x"][:6], state["x"][6:], None, np.zeros(3), np.zeros(3), {})  # perfect navigation
    return algorithm1.hard_chain(ev, shapes, True, state, {}, np.zeros(3 * Np), seen), ev


def _events(out: algorithm1.Kinematics) -> list[str]:
    failed = {row.name: bool(out.flags.get(row.ran)) and not out.flags.get(row.ok) for row in PMPC_CHAIN}
    solvers = {row.name: "x" for row in PMPC_CHAIN}
    return [kind for kind, _ in PMPC_CHAIN.events(failed, solvers, solvers)]


def test_a_failed_fallback_is_retried_with_the_second_solver_and_recorded():
    out, ev = _hard_chain({"hmpc": False, "rescue": False, "backup": True})
    assert out.flags["b_ok"] and out.iterations[1] == 9.0, out
    assert np.array_equal(np.asarray(out.O).ravel(), np.full(6, 0.1)), "the backup's plan"
    assert _events(out) == ["hmpc_infeasible", "fallback_retried"]
    assert all(np.array_equal(ev.nominals[name], np.full(6 * Nc, 0.5)) for name in ("hmpc", "rescue", "backup")), (
        "both fallbacks linearise where HMPC did"
    )
    out, _ = _hard_chain({"hmpc": False, "rescue": False, "backup": False})
    assert not out.flags["b_ok"] and np.array_equal(np.asarray(out.O).ravel(), np.zeros(6)), (
        "every link failed: the velocity is held"
    )
    assert _events(out) == ["hmpc_infeasible", "fallback_retried", "fallback_failed"]


def test_bounds_kept_at_the_checkpoints_hold_over_the_whole_horizon():
    """LTV keeps the frozen form's checkpoints (1..Nc and Np): past Nc the predicted attitude is
    only nearly affine, so check the whole nonlinear predicted horizon of HMPC's plans on states
    that case2-ltv visits in its docking phase, where the hard bounds bind."""
    from app.simulate import simulate

    cfg = load_config("case2-ltv", {"duration": 17.0})
    run = simulate(cfg)
    ref = run_reference(cfg)
    p = cfg.pmpc
    hmpc = KinematicMPC(soft=False, T=T, Np=Np, Nc=Nc, solver=cfg.solver, prediction="ltv")
    hmpc.set_input_bounds(p.u_min, p.u_max)
    hmpc.set_speed_bounds(p.sway_max, p.heave_max)
    hmpc.set_weights(Weights(Q=p.Q, R=p.R, roll_weight=p.roll_weight, velocity_penalty=p.velocity_bound_penalty))
    b = cfg.constraints.docking
    hmpc.set_state_bounds(b, cfg.constraints.z_max)
    worst, solved = 0.0, 0
    for k in range(cfg.allocator.k_T2, run.log.n - 1, 3):
        eta, nu_prev = run.log.x[k, :6], run.log.x[k - 1, 6:]
        sol = hmpc.solve(eta, nu_prev, ref[k + 1 : k + 1 + Np])
        if not sol.success:
            continue
        solved += 1
        U = hmpc._x_opt[: 6 * Nc].reshape(Nc, 6).T
        poses = nonlinear_rollout(eta, nu_prev, U)
        excess = np.maximum.reduce(
            [poses[3] - b.roll_max, b.roll_min - poses[3], poses[4] - b.pitch_max, b.pitch_min - poses[4]]
        )
        worst = max(worst, excess.max())
    assert solved >= 20, f"only {solved} docking-phase states solved"
    assert worst < 1e-4, f"the predicted attitude leaves the docking bounds by {worst:.2e} rad between checkpoints"
