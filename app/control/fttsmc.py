"""Finite-time terminal sliding-mode velocity controller (Eqs. 35-42).

Discrete form of Eq. 38 with both integrals as ``T * sum`` (SPEC section 4; Eq. 40 drops one
``T``). Beyond the paper (SPEC section 4b, docs/smooth-control.md): the reaching law and the
``sig^r_e(e)`` term solved by implicit Euler (``fttsmc.discretization``), and the integrals held or
bled back while an axis saturates (``fttsmc.anti_windup``). The gains and both options are inputs
of the compiled step, so they can change between samples.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from app.config.schema import FTTSMCConfig
from app.control.sig import sig
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel, internal_forces
from app.sim.params import VehicleParams

GAINS = ("C1", "C2", "k1", "k2", "r_e", "r_s")
OPTIONS = ("implicit", "anti_windup", "back_gain")  # the discretization and anti-windup options, as numbers
ANTI_WINDUP = {"none": 0.0, "conditional": 1.0, "back-calculation": 2.0}
NEWTON_STEPS = 8  # from the upper bracket, within log(2)/r of the root: machine precision (docs/smooth-control.md)


def implicit_root(c: ca.SX, a: ca.SX, b: ca.SX, r: ca.SX) -> ca.SX:
    """The unique ``x`` with ``(1 + a) x + b sig^r(x) = c`` (a, b > 0, 0 < r < 1), elementwise: an
    implicit-Euler step of ``x' = -(a x + b sig^r(x)) / T``. Closed form for ``r = 1/2`` (a quadratic
    in ``sqrt|x|``); otherwise Newton on ``z = log|x|``, where the equation is convex and increasing,
    from the upper bracket, so the iterates fall monotonically onto the root; never below the lower
    bracket (the safeguard)."""
    m = ca.fabs(c)
    half = 2 * m / (b + ca.sqrt(b**2 + 4 * (1 + a) * m))  # sqrt|x|, the root's stable form
    g = ca.fmax(m, 1e-300)  # log of zero avoided; c = 0 gives x = 0 through sign(c)
    z_hi = ca.fmin(ca.log(g / (1 + a)), ca.log(g / b) / r)
    z_lo = ca.fmin(ca.log(g / (2 * (1 + a))), ca.log(g / (2 * b)) / r)
    z = z_hi
    for _ in range(NEWTON_STEPS):
        lin, frac = (1 + a) * ca.exp(z), b * ca.exp(r * z)
        z = ca.fmax(z - (lin + frac - g) / (lin + r * frac), z_lo)
    return ca.sign(c) * ca.if_else(r == 0.5, half**2, ca.exp(z))


def fttsmc_function(model: VehicleModel, T: float) -> ca.Function:
    """``(nu, nu_r, nu_r_dot, tau_d_hat, int_e, int_sig, tau_max, gains, options) -> (tau, s, int_e,
    int_sig)``; ``tau`` is the command, ``tau_max`` (6,; inf where unlimited) the actuators' limit."""
    nu, nu_r, nu_r_dot, tau_d_hat = (ca.SX.sym(n, 6) for n in ("nu", "nu_r", "nu_r_dot", "tau_d_hat"))
    int_e, int_sig, tau_max = ca.SX.sym("int_e", 6), ca.SX.sym("int_sig", 6), ca.SX.sym("tau_max", 6)
    C1, C2, k1, k2, r_e, r_s = (ca.SX.sym(n, 6) for n in GAINS)
    implicit, anti_windup, back_gain = (ca.SX.sym(n) for n in OPTIONS)
    e = nu - nu_r  # Eq. 35
    # explicit (the paper): Eqs. 38/40 and 42 sampled
    int_e_next = int_e + T * e
    int_sig_next = int_sig + T * sig(e, r_e)
    s = e + C1 * int_e_next + C2 * int_sig_next  # Eqs. 38/40
    mu = C1 * e + C2 * sig(e, r_e) + k1 * s + k2 * sig(s, r_s)  # Eq. 42
    # implicit: s+ = s - T (k1 s+ + k2 sig(s+)), then e+ + I + T (C1 e+ + C2 sig(e+)) = s+ (docs/smooth-control.md)
    integral = C1 * int_e + C2 * int_sig
    s_now = e + integral
    s_plus = implicit_root(s_now, T * k1, T * k2, r_s)
    e_plus = implicit_root(s_plus - integral, T * C1, T * C2, r_e)
    int_e_next = ca.if_else(implicit, int_e + T * e_plus, int_e_next)
    int_sig_next = ca.if_else(implicit, int_sig + T * sig(e_plus, r_e), int_sig_next)
    s = ca.if_else(implicit, s_now, s)
    mu = ca.if_else(implicit, (e - e_plus) / T, mu)
    M = np.diag(model.M)
    tau = internal_forces(model.params, nu) - tau_d_hat + M * (nu_r_dot - mu)  # Eq. 41
    # anti-windup: the part of the command the actuators clip (vehicle.tau_max)
    excess = tau - ca.fmin(ca.fmax(tau, -tau_max), tau_max)
    held = ca.if_else(excess != 0, int_e, int_e_next), ca.if_else(excess != 0, int_sig, int_sig_next)
    bled = int_e_next + back_gain * excess / (M * k1 * C1)  # the surface's integral gives the excess back
    int_e_next = ca.if_else(anti_windup == 1, held[0], ca.if_else(anti_windup == 2, bled, int_e_next))
    int_sig_next = ca.if_else(anti_windup == 1, held[1], int_sig_next)
    inputs = [nu, nu_r, nu_r_dot, tau_d_hat, int_e, int_sig, tau_max, C1, C2, k1, k2, r_e, r_s]
    names = ["nu", "nu_r", "nu_r_dot", "tau_d_hat", "int_e", "int_sig", "tau_max", *GAINS]
    return ca.Function(
        "fttsmc",
        [*inputs, implicit, anti_windup, back_gain],
        [tau, s, int_e_next, int_sig_next],
        [*names, *OPTIONS],
        ["tau", "s", "int_e_next", "int_sig_next"],
    )


def fttsmc_step(params: VehicleParams, T: float) -> ca.Function:
    """:func:`fttsmc_function` compiled, built only when its library is missing (kept in app.sim.cache)."""
    key = shape_key(("app.control.fttsmc", "app.control.sig", "app.sim.model"), params=params, T=T)
    return compiled("fttsmc", lambda: fttsmc_function(VehicleModel(params), T), key)


class FTTSMC(BufferedBlock):
    """Drives the body velocity ``nu`` to the reference ``nu_r`` in finite time (Proposition 2)."""

    PARAMETERS = (*GAINS, *OPTIONS)  # edited in place by set_gains
    STATE = ("int_e", "int_sig")  # the surface integrals

    def __init__(self, model: VehicleModel, T: float, cfg: FTTSMCConfig) -> None:
        super().__init__(fttsmc_step(model.params, T))
        self.set_gains(cfg)

    def set_gains(self, cfg: FTTSMCConfig) -> None:
        for name in GAINS:
            self.buffer.inputs[name][:] = getattr(cfg, name)
        self.buffer.inputs["implicit"][:] = cfg.discretization == "implicit"
        self.buffer.inputs["anti_windup"][:] = ANTI_WINDUP[cfg.anti_windup]
        self.buffer.inputs["back_gain"][:] = cfg.back_calculation_gain
