"""The kinematic prediction model (Eqs. 17-22) and its closed-form QP."""

import casadi as ca
import numpy as np

from app.control.mpc import condensed_qp
from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS
from app.sim.plant import Plant
from tests.control.prediction import prediction_function

T, Np, Nc = 0.01, 35, 3
rng = np.random.default_rng(7)


def test_prediction_matches_the_plant_kinematics_over_one_step():
    """eta(k+1|k) = eta + T J(eta) nu (Eq. 17) against the exact kinematics under the same velocity."""
    model = VehicleModel(PAPER_REMUS)
    predict = prediction_function(T, Np, Nc)
    for _ in range(20):
        eta = np.r_[rng.normal(size=3), rng.uniform(-0.3, 0.3, 3)]
        nu = np.r_[rng.uniform(-10, 10, 3), rng.uniform(-0.5, 0.5, 3)]
        predicted = np.asarray(predict(eta, nu, np.zeros((6, Nc))))[:, 0]
        # hold nu by cancelling the dynamics exactly: tau = C nu + D nu
        plant = Plant(model, T, 32, np.r_[eta, nu])
        tau = (model.C(nu) + model.D(nu)) @ nu
        plant.step(tau, np.zeros(6))
        gap = np.abs(plant.eta - predicted).max()
        bound = T**2 * (np.abs(nu[:3]).max() * np.abs(nu[3:]).sum() + np.abs(nu[3:]).sum() ** 2) * 2
        assert gap <= bound + 1e-9, f"one-step prediction off by {gap:.2e} (second-order bound {bound:.2e})"


def test_closed_form_qp_equals_the_rolled_out_prediction_cost():
    """The condensed H, g, A, b reproduce cost and bounded states of the prediction model."""
    qp = condensed_qp(soft=False, T=T, Np=Np, Nc=Nc)
    data = ca.Function("d", [qp.p], [qp.H, qp.g, qp.A, qp.b])
    predict = prediction_function(T, Np, Nc)
    for _ in range(10):
        eta = np.r_[rng.normal(size=3), rng.uniform(-0.3, 0.3, 3)]
        nu_prev = rng.normal(size=6)
        p_ref = rng.normal(size=(Np, 3)) * 3
        Q, R = rng.uniform(0.5, 2, 3), rng.uniform(0.5, 2, 6)
        H, g, A, b = (np.asarray(v) for v in data(np.r_[eta, nu_prev, p_ref.ravel(), Q, R]))
        U = rng.normal(size=(6, Nc)) * 0.1
        x = U.T.ravel()
        poses = np.asarray(predict(eta, nu_prev, U))
        U0 = np.zeros((6, Nc))
        poses0 = np.asarray(predict(eta, nu_prev, U0))

        def cost(P, U_, Q=Q, R=R, p_ref=p_ref):
            return np.sum(Q[:, None] * (P[:3] - p_ref.T) ** 2) + np.sum(R[:, None] * U_**2)

        quad = 0.5 * x @ H @ x + g.ravel() @ x
        assert np.isclose(cost(poses, U) - cost(poses0, U0), quad, rtol=1e-9, atol=1e-9)
        columns = [0, 1, 2, Np - 1]
        states = np.r_[poses[3, columns], poses[4, columns], poses[2, columns]]
        assert np.allclose(A @ x + b.ravel(), states, atol=1e-12)
