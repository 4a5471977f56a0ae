"""FTTSMC (Eqs. 35-42) drives the velocity error to zero within the bound of Eqs. 49 and 53.

In discrete time "zero" is a band: near e = 0 the sampled term ``T C2 sig^r_e(e)`` overshoots, and
the error settles on a period-2 cycle where one step's change ``T C1 |e| + T C2 |e|^(1/2)`` equals
``2 |e|`` (for r_e = 1/2), i.e. ``|e| = (T C2 / (2 - T C1))^2``: 4.5 cm/s in surge at the paper's
T = 0.01 and C2 = 35, 0.03 cm/s at T = 0.001. The test checks both sample times against it.
"""

import numpy as np
import pytest
from numpy.typing import NDArray

from app.config.schema import FTTSMCConfig
from app.control.fttsmc import FTTSMC
from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS
from app.sim.plant import Plant

Vector = NDArray[np.float64]
BAND_MARGIN = 1.1  # the band formula neglects the reaching terms k1 s + k2 sig(s)


def lemma1_time(gamma_lin: Vector, gamma_frac: Vector, exponent: Vector, V0: Vector) -> Vector:
    """Eq. 13: settling time of V' <= -l1 V - l2 V^k (per axis)."""
    return np.log((gamma_lin * V0 ** (1 - exponent) + gamma_frac) / gamma_frac) / (gamma_lin * (1 - exponent))


def finite_time_bound(cfg: FTTSMCConfig, e0: Vector) -> Vector:
    """Eq. 53 per axis with no disturbance (t_r = 0, the sigma term vanishes): reaching (Eq. 49)
    plus sliding. Eq. 53's second term prints r_s; the sliding phase (Eq. 52) has exponent r_e."""
    k1, k2, C1, C2 = (np.asarray(getattr(cfg, n), dtype=np.float64) for n in ("k1", "k2", "C1", "C2"))
    r_s, r_e = np.asarray(cfg.r_s, dtype=np.float64), np.asarray(cfg.r_e, dtype=np.float64)
    V0 = e0**2 / 2  # s(0) = e(0): the integrals start at zero
    reach = lemma1_time(2 * k1, 2 ** ((r_s + 1) / 2) * k2, (r_s + 1) / 2, V0)
    slide = lemma1_time(2 * C1, 2 ** ((r_e + 1) / 2) * C2, (r_e + 1) / 2, V0)
    return reach + slide


def discrete_band(cfg: FTTSMCConfig, T: float) -> Vector:
    """Amplitude of the sampled controller's period-2 cycle around e = 0 (module docstring)."""
    C1, C2 = np.asarray(cfg.C1, dtype=np.float64), np.asarray(cfg.C2, dtype=np.float64)
    return (T * C2 / (2 - T * C1)) ** 2


@pytest.mark.parametrize("T", [0.01, 0.001])
def test_velocity_error_reaches_zero_within_the_finite_time_bound(T):
    cfg = FTTSMCConfig()
    model = VehicleModel(PAPER_REMUS)
    nu_r = np.array([1.0, 0.5, -0.3, 0.1, 0.05, -0.1])
    plant = Plant(model, T, 16, np.zeros(12))
    ctrl = FTTSMC(model, T, cfg)
    steps = round(10.0 / T)
    errors = np.empty((steps, 6))
    for k in range(steps):
        errors[k] = plant.nu - nu_r
        tau = ctrl.step(plant.nu, nu_r, np.zeros(6), np.zeros(6))
        plant.step(tau, np.zeros(6))
    e0 = np.abs(errors[0])
    bound = finite_time_bound(cfg, e0)
    band = BAND_MARGIN * discrete_band(cfg, T)
    for i in range(6):
        outside = np.flatnonzero(np.abs(errors[:, i]) > band[i])
        assert outside.size == 0 or outside[-1] + 1 < steps, f"axis {i}: |e| never stayed within {band[i]:.2e}"
        reached = (outside[-1] + 1) * T if outside.size else 0.0
        assert reached <= bound[i], f"axis {i}: |e| within {band[i]:.2e} from {reached:.2f} s, bound {bound[i]:.2f} s"
