"""The QP path against the ipopt path, and infeasibility handling."""

import math

import numpy as np
import pytest

from app.config.loader import load_config
from app.config.schema import AttitudeBounds, SolverConfig, SolverName
from app.control import algorithm1
from app.control.algorithm1 import SUB_PROBLEMS, Inputs, Shapes, events
from app.control.mpc import KinematicMPC, Weights
from app.control.numeric import NumericEvaluation
from app.control.pmpc import PMPC
from app.sim.trajectory import run_reference
from app.simulate import simulate

cfg = load_config("case2", {"duration": 3.0})
BOUNDS = AttitudeBounds(-math.pi / 36, math.pi / 36, -math.pi / 9, math.pi / 9)


@pytest.fixture(scope="module")
def visited_states():
    run = simulate(cfg)
    ks = np.linspace(1, run.log.n - 40, 15).astype(int)
    return [(k, run.log.x[k, :6], run.log.x[k - 1, 6:], run.log.p_d) for k in ks]


def _mpc(soft: bool, solver: SolverName, tol: float = 1e-8) -> KinematicMPC:
    p = cfg.pmpc
    mpc = KinematicMPC(soft=soft, T=cfg.T, Np=p.Np, Nc=p.Nc, solver=SolverConfig(name=solver, tol=tol))
    mpc.set_input_bounds(p.u_min, p.u_max)
    mpc.set_state_bounds(BOUNDS, 0.0)
    mpc.set_weights(Weights(Q=p.Q, R=p.R, P1=p.P1, P2=p.P2, P3=p.P3, P4=p.P4, Pz=p.infeasible_penalty))
    return mpc


@pytest.mark.parametrize("soft", [False, True], ids=["hmpc", "smpc"])
@pytest.mark.parametrize("solver", ["daqp", "qpoases", "osqp"])
def test_qp_path_agrees_with_ipopt(visited_states, solver, soft):
    """Same problem, same states: the active-set QP solvers match ipopt run to a tight tolerance
    (at ipopt's default 1e-8 the SMPC's flat angular directions, priced at P2 R = 0.001, are only
    resolved to about 1e-2); osqp, a first-order method, to its own accuracy."""
    fast, reference = _mpc(soft, solver), _mpc(soft, "ipopt", tol=1e-12)
    ref = run_reference(cfg)
    worst = 0.0
    for k, eta, nu_prev, _ in visited_states:
        p_ref = ref[k + 1 : k + 1 + cfg.pmpc.Np]
        a, b = fast.solve(eta, nu_prev, p_ref), reference.solve(eta, nu_prev, p_ref)
        assert a.success and b.success, f"{solver}: {a.status}, ipopt: {b.status}"
        worst = max(worst, np.abs(a.u0 - b.u0).max())
    tolerance = 1e-4 if solver != "osqp" else 1e-2
    assert worst < tolerance, f"{solver} and ipopt first increments differ by {worst:.2e} (tolerance {tolerance})"


def test_infeasible_hmpc_reports_failure_and_pmpc_falls_back():
    run_cfg = load_config("case2", {"allocator.k_T1": 0, "allocator.k_T2": 0})
    pmpc = PMPC(run_cfg)
    eta = np.array([0, 0, -1, 0.3, 0.0, 0])  # roll 17 deg, far outside the docking bound of 3 deg
    roll_rate = np.array([0, 0, 0, 0.5, 0, 0])  # and rolling away faster than the inputs can stop
    p_ref = np.zeros((run_cfg.pmpc.Np, 3))
    direct = pmpc.hmpc.solve(eta, roll_rate, p_ref)
    assert not direct.success, "HMPC should be infeasible outside its hard bounds"
    pmpc.hmpc.warm_start["x0"][:] = 0.0  # as before that solve
    ev = NumericEvaluation(pmpc.mpcs, {})
    state = {"x": np.r_[eta, roll_rate], "nu_prev": roll_rate}
    for name, mpc in pmpc.mpcs.items():
        state.update({f"{name}_{key}": value for key, value in mpc.warm_start.items()})
    shapes = Shapes(n_u={name: 6 * mpc.Nc for name, mpc in pmpc.mpcs.items()}, T=run_cfg.T, observer=False)
    inputs = Inputs(p_ref.ravel(), np.zeros(6), 0.0, np.full(6, np.inf), np.zeros(0))
    out = algorithm1.pmpc(ev, shapes, state, {}, inputs, eta, 1.0)  # w_H from k_T1 = k_T2 = 0
    failed = [bool(out.flags[f"{name[0]}_ran"]) and not out.flags[f"{name[0]}_ok"] for name in SUB_PROBLEMS]
    assert [kind for kind, _ in events(failed, ev.status, "qpoases")] == ["hmpc_infeasible"], failed
    assert np.all(np.isfinite(out.O)) and out.flags["r_ok"], "the exact-penalty fallback must give a plan"
    assert out.O[3] < 0, "the fallback must brake the roll rate"
