"""The 6-DOF UUV model (Eqs. 1-9), written once in CasADi symbols.

The same expressions serve the plant integrator, the kinematic prediction model, the sliding-mode
controller, the observer and the nonlinear baseline; numeric evaluation goes through the compiled
``casadi.Function`` objects of :class:`VehicleModel`.

State convention: ``x = [eta, nu]`` with ``eta = [x, y, z, phi, theta, psi]`` (inertial frame) and
``nu = [u, v, w, p, q, r]`` (body frame), SI units and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.sim.params import VehicleParams


def J1(eta: ca.SX) -> ca.SX:
    """Translational velocity transformation, Eq. 4. ``eta`` (6,) -> (3, 3)."""
    cphi, sphi = ca.cos(eta[3]), ca.sin(eta[3])
    cth, sth = ca.cos(eta[4]), ca.sin(eta[4])
    cpsi, spsi = ca.cos(eta[5]), ca.sin(eta[5])
    return ca.vertcat(
        ca.horzcat(cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * sth * cphi),
        ca.horzcat(spsi * cth, cpsi * cphi + spsi * sth * sphi, -cpsi * sphi + spsi * sth * cphi),
        ca.horzcat(-sth, cth * sphi, cth * cphi),
    )


def J2(eta: ca.SX) -> ca.SX:
    """Rotational velocity transformation, Eq. 5. ``eta`` (6,) -> (3, 3)."""
    cphi, sphi = ca.cos(eta[3]), ca.sin(eta[3])
    cth, tth = ca.cos(eta[4]), ca.tan(eta[4])
    return ca.vertcat(
        ca.horzcat(1, sphi * tth, cphi * tth),
        ca.horzcat(0, cphi, -sphi),
        ca.horzcat(0, sphi / cth, cphi / cth),
    )


def J(eta: ca.SX) -> ca.SX:
    """Block-diagonal transformation of Eq. 3. ``eta`` (6,) -> (6, 6)."""
    return ca.diagcat(J1(eta), J2(eta))


def mass_matrix(par: VehicleParams) -> NDArray[np.float64]:
    """Diagonal inertia matrix M of Eq. 6 (rigid body plus added mass). (6, 6)."""
    return np.diag(
        [
            par.m - par.X_udot,
            par.m - par.Y_vdot,
            par.m - par.Z_wdot,
            par.I_xx - par.K_pdot,
            par.I_yy - par.M_qdot,
            par.I_zz - par.N_rdot,
        ]
    )


def rigid_body_coriolis(par: VehicleParams, nu: ca.SX) -> ca.SX:
    """C_RB(nu), Eq. 7. (6, 6)."""
    u, v, w, p, q, r = (nu[i] for i in range(6))
    m = par.m
    return ca.vertcat(
        ca.horzcat(0, 0, 0, 0, m * w, -m * v),
        ca.horzcat(0, 0, 0, -m * w, 0, m * u),
        ca.horzcat(0, 0, 0, m * v, -m * u, 0),
        ca.horzcat(0, m * w, -m * v, 0, par.I_zz * r, -par.I_yy * q),
        ca.horzcat(-m * w, 0, m * u, -par.I_zz * r, 0, par.I_xx * p),
        ca.horzcat(m * v, -m * u, 0, par.I_yy * q, -par.I_xx * p, 0),
    )


def added_mass_coriolis(par: VehicleParams, nu: ca.SX) -> ca.SX:
    """C_A(nu), Eq. 8 (the added-mass derivatives inside). (6, 6)."""
    u, v, w, p, q, r = (nu[i] for i in range(6))
    Xu, Yv, Zw = par.X_udot * u, par.Y_vdot * v, par.Z_wdot * w
    Kp, Mq, Nr = par.K_pdot * p, par.M_qdot * q, par.N_rdot * r
    return ca.vertcat(
        ca.horzcat(0, 0, 0, 0, -Zw, Yv),
        ca.horzcat(0, 0, 0, Zw, 0, -Xu),
        ca.horzcat(0, 0, 0, -Yv, Xu, 0),
        ca.horzcat(0, -Zw, Yv, 0, -Nr, Mq),
        ca.horzcat(Zw, 0, -Xu, Nr, 0, -Kp),
        ca.horzcat(-Yv, Xu, 0, -Mq, Kp, 0),
    )


def coriolis(par: VehicleParams, nu: ca.SX) -> ca.SX:
    """C(nu) = C_RB + C_A, Eqs. 7-8. (6, 6)."""
    return rigid_body_coriolis(par, nu) + added_mass_coriolis(par, nu)


def damping(par: VehicleParams, nu: ca.SX) -> ca.SX:
    """Hydrodynamic damping D(nu) of Eq. 9 (positive definite for negative coefficients). (6, 6)."""
    linear = [par.X_u, par.Y_v, par.Z_w, par.K_p, par.M_q, par.N_r]
    quadratic = [par.X_uu, par.Y_vv, par.Z_ww, par.K_pp, par.M_qq, par.N_rr]
    return -ca.diag(ca.vertcat(*[linear[i] + quadratic[i] * ca.fabs(nu[i]) for i in range(6)]))


def internal_forces(par: VehicleParams, nu: ca.SX) -> ca.SX:
    """``C(nu) nu + D(nu) nu``, the velocity-dependent terms of Eq. 2. (6,)."""
    return ca.mtimes(coriolis(par, nu) + damping(par, nu), nu)


def added_mass(par: VehicleParams) -> NDArray[np.float64]:
    """The diagonal of M_A, the added-mass part of M (Eq. 6). (6,)."""
    return -np.array([par.X_udot, par.Y_vdot, par.Z_wdot, par.K_pdot, par.M_qdot, par.N_rdot])


def current_velocity(speed: float, heading: float) -> NDArray[np.float64]:
    """The current's velocity in NED, horizontal, flowing towards ``heading`` (rad from x to y). (3,)."""
    return np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])  # the C library's, as the loop's


def relative_velocity(eta: ca.SX, nu: ca.SX, v_c: ca.SX | NDArray[np.float64]) -> tuple[ca.SX, ca.SX]:
    """``(nu_r, v_c_b)``: the velocity relative to the water ``nu - [R(eta)^T v_c; 0]`` (6,) and the
    current in the body frame (3,), for a current ``v_c`` (3,; numbers or a symbol) constant in NED."""
    v_c_b = ca.mtimes(J1(eta).T, v_c if isinstance(v_c, ca.SX) else ca.DM(v_c))
    return nu - ca.vertcat(v_c_b, ca.SX.zeros(3)), v_c_b


def current_forces(par: VehicleParams, eta: ca.SX, nu: ca.SX, v_c: ca.SX | NDArray[np.float64]) -> ca.SX:
    """What a current ``v_c`` (3,; NED, constant and irrotational; numbers or a symbol) adds to the
    still-water forces ``C(nu) nu + D(nu) nu`` of Eq. 2 (Fossen 2011, section 10.3): the added-mass
    Coriolis and the damping act on the relative velocity ``nu_r`` and the added mass on its
    derivative, ``M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r = tau +
    tau_d``, where ``nu_r_dot = nu_dot + [omega x v_c_b; 0]`` since ``v_c_b = R^T v_c`` turns with the
    body. Written as a difference, it is exactly zero at ``v_c = 0`` (``nu_r`` is then ``nu``), so a
    plant whose current is an input runs still water to the bit of the still-water model. (6,)."""
    nu_r, v_c_b = relative_velocity(eta, nu, v_c)
    turning = ca.vertcat(ca.cross(nu[3:], v_c_b), ca.SX.zeros(3))  # nu_r_dot - nu_dot
    in_water = ca.mtimes(added_mass_coriolis(par, nu_r) + damping(par, nu_r), nu_r)
    still = ca.mtimes(added_mass_coriolis(par, nu) + damping(par, nu), nu)
    return (in_water - still) + added_mass(par) * turning


def state_derivative(
    par: VehicleParams, x: ca.SX, tau: ca.SX, tau_d: ca.SX, v_c: ca.SX | NDArray[np.float64] | None = None
) -> ca.SX:
    """Continuous dynamics Eqs. 1-2: ``x_dot = [J(eta) nu, M^-1 (tau + tau_d - C nu - D nu)]``, in a
    current ``v_c`` (3,; NED; numbers or a symbol; None: still water) less :func:`current_forces`.
    The kinematics stay on the ground velocity ``nu``."""
    eta, nu = x[:6], x[6:]
    M_inv = 1.0 / np.diag(mass_matrix(par))
    forces = tau + tau_d - internal_forces(par, nu)
    if v_c is not None:
        forces = forces - current_forces(par, eta, nu, v_c)
    return ca.vertcat(ca.mtimes(J(eta), nu), M_inv * forces)


def current_effect(par: VehicleParams, x: ca.SX, v_c: NDArray[np.float64]) -> ca.SX:
    """What a current ``v_c`` adds to the still-water model of Eq. 2 as a force: ``M (nu_dot in the
    current - nu_dot in still water)`` at the state ``x``, the part of the lumped disturbance the
    observer (Eq. 32), which knows only the still-water model, has to absorb. (6,)."""
    zero = ca.SX.zeros(6)
    M = np.diag(mass_matrix(par))
    return ca.DM(M) * (state_derivative(par, x, zero, zero, v_c)[6:] - state_derivative(par, x, zero, zero)[6:])


def current_effect_series(par: VehicleParams, x: NDArray[np.float64], v_c: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`current_effect` at each of the states ``x`` (N, 12): the current's share of the lumped
    disturbance over a run (N, 6)."""
    state = ca.SX.sym("x", 12)
    effect = ca.Function("current_effect", [state], [current_effect(par, state, v_c)])
    return np.asarray(effect.map(len(x))(x.T)).T.reshape(len(x), 6)


@dataclass(frozen=True)
class VehicleModel:
    """A parameter set with its compiled numeric functions."""

    params: VehicleParams
    M: NDArray[np.float64] = field(init=False)
    J_fn: ca.Function = field(init=False)
    C_fn: ca.Function = field(init=False)
    D_fn: ca.Function = field(init=False)

    def __post_init__(self) -> None:
        eta, nu = ca.SX.sym("eta", 6), ca.SX.sym("nu", 6)
        par = self.params
        object.__setattr__(self, "M", mass_matrix(par))
        object.__setattr__(self, "J_fn", ca.Function("J", [eta], [J(eta)]))
        object.__setattr__(self, "C_fn", ca.Function("C", [nu], [coriolis(par, nu)]))
        object.__setattr__(self, "D_fn", ca.Function("D", [nu], [damping(par, nu)]))

    def J(self, eta: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.J_fn(eta))

    def C(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.C_fn(nu))

    def D(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.D_fn(nu))
