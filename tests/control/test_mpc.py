"""The QP path against the ipopt path, and infeasibility handling."""

import math

import numpy as np
import pytest

from app.config.loader import load_config
from app.config.schema import AttitudeBounds, SolverConfig, SolverName
from app.control.mpc import KinematicMPC, Weights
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
    resolved to about 1e-2); osqp, a first-order method, to its own accuracy: on SMPC it was off by
    up to 4.8e-2 (heave; 2.0e-2 in roll) at the states of runs started 0 to 1e-7 m apart (AMD EPYC,
    initial.perturbation), 3.3e-3 at 0 only, so 0.1 holds on any path; on HMPC by 2e-8."""
    fast, reference = _mpc(soft, solver), _mpc(soft, "ipopt", tol=1e-12)
    ref = run_reference(cfg)
    worst = 0.0
    for k, eta, nu_prev, _ in visited_states:
        p_ref = ref[k + 1 : k + 1 + cfg.pmpc.Np]
        a, b = fast.solve(eta, nu_prev, p_ref), reference.solve(eta, nu_prev, p_ref)
        assert a.success and b.success, f"{solver}: {a.status}, ipopt: {b.status}"
        worst = max(worst, np.abs(a.u0 - b.u0).max())
    tolerance = 1e-4 if solver != "osqp" else 0.1
    assert worst < tolerance, f"{solver} and ipopt first increments differ by {worst:.2e} (tolerance {tolerance})"


def test_infeasible_hmpc_reports_failure_and_pmpc_falls_back():
    eta = np.array([0, 0, -1, 0.3, 0.0, 0])  # roll 17 deg, far outside the docking bound of 3 deg
    roll_rate = np.array([0, 0, 0, 0.5, 0, 0])  # and rolling away faster than the inputs can stop
    overrides = {"allocator.k_T1": 0, "allocator.k_T2": 0}  # w_H = 1 from the first sample: HMPC alone
    run_cfg = load_config("case2", overrides)
    direct = PMPC(run_cfg).mpcs["hmpc"].solve(eta, roll_rate, np.zeros((run_cfg.pmpc.Np, 3)))
    assert not direct.success, "HMPC should be infeasible outside its hard bounds"
    start = {"initial.eta0": eta.tolist(), "initial.nu0": roll_rate.tolist(), "duration": 2 * run_cfg.T}
    run = simulate(load_config("case2", {**overrides, **start, "solver.fused": "off"}))
    assert [e.kind for e in run.events if e.k == 0] == ["hmpc_infeasible"], run.events
    O = run.log.nu_cmd[0] - roll_rate  # Eq. 37: nu_cmd(0) = nu_r(0) = nu(-1) + O(0)
    assert np.all(np.isfinite(O)), "the exact-penalty fallback must give a plan"
    assert O[3] < 0, f"the fallback must brake the roll rate (its roll increment is {O[3]:.3g})"
