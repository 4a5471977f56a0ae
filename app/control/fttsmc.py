"""Finite-time terminal sliding-mode velocity controller (Eqs. 35-42).

Discrete form of Eq. 38 with both integrals as ``T * sum`` (SPEC section 4; Eq. 40 drops one
``T``). The gains are inputs of the compiled step, so they can change between samples.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.config.schema import FTTSMCConfig
from app.control.sig import sig
from app.sim.buffered import BufferedFunction
from app.sim.compiled import compiled, shape_key
from app.sim.model import VehicleModel, internal_forces
from app.sim.params import VehicleParams

GAINS = ("C1", "C2", "k1", "k2", "r_e", "r_s")


def fttsmc_function(model: VehicleModel, T: float) -> ca.Function:
    """``(nu, nu_r, nu_r_dot, tau_d_hat, int_e, int_sig, gains) -> (tau, s, int_e, int_sig)``."""
    nu, nu_r, nu_r_dot, tau_d_hat = (ca.SX.sym(n, 6) for n in ("nu", "nu_r", "nu_r_dot", "tau_d_hat"))
    int_e, int_sig = ca.SX.sym("int_e", 6), ca.SX.sym("int_sig", 6)
    C1, C2, k1, k2, r_e, r_s = (ca.SX.sym(n, 6) for n in ("C1", "C2", "k1", "k2", "r_e", "r_s"))
    e = nu - nu_r  # Eq. 35
    int_e_next = int_e + T * e
    int_sig_next = int_sig + T * sig(e, r_e)
    s = e + C1 * int_e_next + C2 * int_sig_next  # Eqs. 38/40
    mu = C1 * e + C2 * sig(e, r_e) + k1 * s + k2 * sig(s, r_s)  # Eq. 42
    M = np.diag(model.M)
    tau = internal_forces(model.params, nu) - tau_d_hat + M * (nu_r_dot - mu)  # Eq. 41
    inputs = [nu, nu_r, nu_r_dot, tau_d_hat, int_e, int_sig, C1, C2, k1, k2, r_e, r_s]
    names = ["nu", "nu_r", "nu_r_dot", "tau_d_hat", "int_e", "int_sig", "C1", "C2", "k1", "k2", "r_e", "r_s"]
    return ca.Function(
        "fttsmc", inputs, [tau, s, int_e_next, int_sig_next], names, ["tau", "s", "int_e_next", "int_sig_next"]
    )


def fttsmc_step(params: VehicleParams, T: float) -> ca.Function:
    """:func:`fttsmc_function` compiled, built only when its library is missing (kept in app.sim.cache)."""
    key = shape_key(("app.control.fttsmc", "app.control.sig", "app.sim.model"), params=params, T=T)
    return compiled("fttsmc", lambda: fttsmc_function(VehicleModel(params), T), key)


class FTTSMC:
    """Drives the body velocity ``nu`` to the reference ``nu_r`` in finite time (Proposition 2)."""

    def __init__(self, model: VehicleModel, T: float, cfg: FTTSMCConfig) -> None:
        self._step = BufferedFunction(fttsmc_step(model.params, T))
        self.set_gains(cfg)

    @property
    def buffer(self) -> BufferedFunction:
        """Eq. 41 for one sample, with its buffers (app.control.algorithm1 composes it)."""
        return self._step

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        """The gain arrays of the step, edited in place by :meth:`set_gains`."""
        return {name: self._step.inputs[name] for name in GAINS}

    @property
    def state(self) -> dict[str, NDArray[np.float64]]:
        """The surface integrals carried from sample to sample."""
        return {"int_e": self._step.inputs["int_e"], "int_sig": self._step.inputs["int_sig"]}

    def set_gains(self, cfg: FTTSMCConfig) -> None:
        for name in GAINS:
            self._step.inputs[name][:] = getattr(cfg, name)

    def step(
        self,
        nu: NDArray[np.float64],
        nu_r: NDArray[np.float64],
        nu_r_dot: NDArray[np.float64],
        tau_d_hat: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The control ``tau`` (6,) of Eq. 41 for this sample; advances the surface integrals."""
        out = self._step(nu=nu, nu_r=nu_r, nu_r_dot=nu_r_dot, tau_d_hat=tau_d_hat)
        self._step.inputs["int_e"][:] = out["int_e_next"]
        self._step.inputs["int_sig"][:] = out["int_sig_next"]
        return out["tau"]
