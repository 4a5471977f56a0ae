"""Kinematic prediction model of the PMPC (Eqs. 17-22).

``X(k) = [eta(k); nu(k-1)]``, input ``u(k) = nu(k) - nu(k-1)``, ``A = [[I, T J], [0, I]]``,
``B = [[T J], [I]]`` with ``J = J(eta(k))`` frozen over the horizon (SPEC section 2). Inputs past
the control horizon ``Nc`` are zero: the velocity is held.

A consequence of freezing ``J`` (SPEC section 3): the angular increments change the predicted
attitude but never the predicted positions, so the MPC does not turn the vehicle; it crabs.
"""

from __future__ import annotations

import casadi as ca

from app.sim.model import J


def predict(eta: ca.SX, nu_prev: ca.SX, U: ca.SX, T: float, Np: int) -> ca.SX:
    """Predicted poses ``eta(k+i|k)``, i = 1..Np, as a (6, Np) matrix (Eq. 21).

    ``U`` is (6, Nc): the increments ``u(k|k) .. u(k+Nc-1|k)``; ``Nc <= Np``.
    """
    Nc = U.shape[1]
    A_eta = T * J(eta)  # the T J(k) block of A(k) and B(k)
    poses = []
    pose, velocity = eta, nu_prev
    for i in range(Np):
        if i < Nc:
            velocity = velocity + U[:, i]
        pose = pose + ca.mtimes(A_eta, velocity)
        poses.append(pose)
    return ca.horzcat(*poses)


def prediction_function(T: float, Np: int, Nc: int) -> ca.Function:
    """Numeric form of :func:`predict`, for tests and plots: (eta, nu_prev, U) -> (6, Np)."""
    eta, nu_prev, U = ca.SX.sym("eta", 6), ca.SX.sym("nu_prev", 6), ca.SX.sym("U", 6, Nc)
    return ca.Function("predict", [eta, nu_prev, U], [predict(eta, nu_prev, U, T, Np)])
