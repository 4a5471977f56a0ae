"""RBF-network disturbance observers (Eqs. 32-34, Proposition 1).

The finite-time observer (FTRBFDO) is Eq. 32 with the sign-preserving powers ``sig^m``, ``sig^n``
(SPEC section 4); the asymptotic one of Fig. 20 is the same network with ``a = b = 0``.

Discretisation: the model part of Eq. 32, ``M^-1 [tau + tau_d_hat - C(nu) nu - D(nu) nu]``, is
integrated over the sample with the vehicle model's own RK4 step (the inputs are held, as in the
plant), the correction terms ``a sig^m + b sig^n`` and the weight law by forward Euler (their gains
are far below ``1/T``). Integrating the stiff sway damping by Euler instead would leave a
discretisation residual of hundreds of newtons at 10 m/s that the network would have to learn.

The paper gives no centres, widths, neuron count or learning rates; our defaults (config schema)
place the centres on the diagonal of the (tau, nu) input box and use wide Gaussians, so the network
acts as a smooth, adaptive function of its inputs, and set ``mu1`` per axis in proportion to the
axis inertia so that every axis adapts at a similar rate.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import ObserverConfig
from app.control.sig import sig
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel
from app.sim.params import VehicleParams
from app.sim.plant import velocity_step_function

PARAMETERS = ("c_tau", "c_nu", "w_tau", "w_nu", "a", "b", "m", "n", "mu1", "mu2")


def rbf_centres(cfg: ObserverConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centres ``c_ij`` in the tau and nu inputs, each (6, r): evenly spaced on the box diagonal."""
    spread = np.linspace(-1.0, 1.0, cfg.neurons) if cfg.neurons > 1 else np.zeros(1)
    return np.outer(cfg.tau_span, spread), np.outer(cfg.nu_span, spread)


def observer_function(model: VehicleModel, T: float, neurons: int, substeps: int) -> ca.Function:
    """One observer sample: ``(nu, nu_prev, tau_prev, tau_d_hat_prev, z, W, ...) -> (tau_d_hat, z, W, omega)``."""
    r = neurons
    nu, nu_prev, tau_prev, tau_d_hat_prev, z = (
        ca.SX.sym(n, 6) for n in ("nu", "nu_prev", "tau_prev", "tau_d_hat_prev", "z")
    )
    W = ca.SX.sym("W", 6, r)
    c_tau, c_nu = ca.SX.sym("c_tau", 6, r), ca.SX.sym("c_nu", 6, r)
    w_tau, w_nu = ca.SX.sym("w_tau", 6), ca.SX.sym("w_nu", 6)
    a, b, m, n, mu2 = (ca.SX.sym(s) for s in ("a", "b", "m", "n", "mu2"))
    mu1 = ca.SX.sym("mu1", 6)
    nominal = velocity_step_function(model, T, substeps)
    omega_prev = nu_prev - z  # Eq. 34 at k-1
    correction = a * sig(omega_prev, m) + b * sig(omega_prev, n)  # Eq. 32
    model_increment = nominal(nu_prev, tau_prev + tau_d_hat_prev) - nu_prev  # integral of M^-1 [...] over T
    z_next = z + model_increment + T * correction
    omega = nu - z_next  # Eq. 34
    ones = ca.DM.ones(1, r)
    d_tau = (ca.mtimes(tau_prev, ones) - c_tau) / ca.mtimes(w_tau, ones)
    d_nu = (ca.mtimes(nu_prev, ones) - c_nu) / ca.mtimes(w_nu, ones)
    zeta = ca.exp(-(d_tau**2 + d_nu**2) / 2)  # Gaussian kernels of Eq. 33, input x_i = [tau_i, nu_i](k-1)
    W_next = W + T * ca.mtimes(ca.diag(mu1), zeta * ca.mtimes(omega, ones) - mu2 * W)  # Proposition 1
    tau_d_hat = ca.sum2(W_next * zeta)  # Eq. 33
    inputs = [nu, nu_prev, tau_prev, tau_d_hat_prev, z, W, c_tau, c_nu, w_tau, w_nu, a, b, m, n, mu1, mu2]
    names = [
        "nu",
        "nu_prev",
        "tau_prev",
        "tau_d_hat_prev",
        "z",
        "W",
        "c_tau",
        "c_nu",
        "w_tau",
        "w_nu",
        "a",
        "b",
        "m",
        "n",
        "mu1",
        "mu2",
    ]
    return ca.Function(
        "observer", inputs, [tau_d_hat, z_next, W_next, omega], names, ["tau_d_hat", "z_next", "W_next", "omega"]
    )


def observer_step(params: VehicleParams, T: float, neurons: int, substeps: int) -> ca.Function:
    """:func:`observer_function` compiled, built only when its library is missing (kept in app.sim.cache)."""
    modules = ("app.control.observer", "app.control.sig", "app.sim.model", "app.sim.plant")
    key = shape_key(modules, params=params, T=T, neurons=neurons, substeps=substeps)
    return compiled("observer", lambda: observer_function(VehicleModel(params), T, neurons, substeps), key)


class RBFObserver(BufferedBlock):
    """Estimates the lumped disturbance ``tau_d_hat`` (6,) from the measured velocities and controls
    (Eqs. 32-34); ``observer.kind`` is the finite-time observer or the asymptotic one of Fig. 20."""

    PARAMETERS = PARAMETERS  # centres, widths and gains, edited in place by set_gains
    STATE = ("z", "W", "tau_d_hat_prev")  # nu(k-1) and tau(k-1) are the loop's

    def __init__(
        self, model: VehicleModel, T: float, substeps: int, cfg: ObserverConfig, nu0: NDArray[np.float64]
    ) -> None:
        super().__init__(observer_step(model.params, T, cfg.neurons, substeps))
        self.set_gains(cfg)
        self.buffer.inputs["z"][:] = nu0

    @property
    def weights(self) -> NDArray[np.float64]:
        return self.buffer.inputs["W"]

    def set_gains(self, cfg: ObserverConfig) -> None:
        finite_time = cfg.kind == "finite-time"
        c_tau, c_nu = rbf_centres(cfg)
        for name, value in (
            ("c_tau", c_tau.T.ravel()),
            ("c_nu", c_nu.T.ravel()),
            ("w_tau", cfg.width_tau),
            ("w_nu", cfg.width_nu),
            ("a", cfg.a if finite_time else 0.0),
            ("b", cfg.b if finite_time else 0.0),
            ("m", cfg.m),
            ("n", cfg.n),
            ("mu1", cfg.mu1),
            ("mu2", cfg.mu2),
        ):
            self.buffer.inputs[name][:] = value
